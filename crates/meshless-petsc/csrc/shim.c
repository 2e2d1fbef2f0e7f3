#include "shim.h"

MPI_Comm meshless_comm_world(void) { return MPI_COMM_WORLD; }

int meshless_allgather_doubles(MPI_Comm comm, const double *values, int count, double *out) {
  return MPI_Allgather(values, count, MPI_DOUBLE, out, count, MPI_DOUBLE, comm);
}

int meshless_mpi_initialized(void) {
  int flag = 0;
  MPI_Initialized(&flag);
  return flag;
}
