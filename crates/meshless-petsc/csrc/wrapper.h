/* The PETSc API the bindings cover (Mat, Vec, KSP, PC, MatNullSpace, options, errors) and the
 * MPI shims of shim.c: MPI_COMM_WORLD and the datatypes are macros in every MPI implementation,
 * so they are reached through functions rather than through their ABI. */
#include <petscksp.h>
#include "shim.h"
