#include <mpi.h>

/* MPI_COMM_WORLD (a macro, an address in Open MPI and an integer in MPICH). */
MPI_Comm meshless_comm_world(void);
/* MPI_Allgather of `count` doubles from every rank into `out` (size × count, in rank order). */
int meshless_allgather_doubles(MPI_Comm comm, const double *values, int count, double *out);
/* MPI_Initialized. */
int meshless_mpi_initialized(void);
/* MPI_Allreduce (sum, in place) of `count` doubles. */
int meshless_allreduce_sum_doubles(MPI_Comm comm, double *values, int count);
/* MPI_Bcast of `count` bytes from `root`. */
int meshless_broadcast_bytes(MPI_Comm comm, char *bytes, int count, int root);
