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

int meshless_allreduce_sum_doubles(MPI_Comm comm, double *values, int count) {
  return MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_DOUBLE, MPI_SUM, comm);
}

int meshless_broadcast_bytes(MPI_Comm comm, char *bytes, int count, int root) {
  return MPI_Bcast(bytes, count, MPI_CHAR, root, comm);
}
