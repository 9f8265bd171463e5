// The sum of the CNN's 2.13 M fp32 gradients between the ranks of one machine, four ways (issue
// 22, docs/RESULTS.md): blocking MPI_Allreduce, MPI_Iallreduce polled (libnbc: what the host used
// first), MPI_Iallreduce polled with naps, and a ring allreduce on non-blocking point-to-point
// messages (what core/host/job.cc does for sums of 65,536 numbers or more, and with two ranks from
// 1,024). The size in floats is the argument (default the CNN's 2,130,000); 50 calls each, the time
// a call to 0.01 ms. Plain MPI, no mimic:
//   mpicc -O2 -march=native bench/mpi_allreduce.c -o /tmp/mpi_allreduce
//   chrt -f 1 mpirun -np 2 --allow-run-as-root /tmp/mpi_allreduce [N]  # real-time: near-idle cores; N floats (2,130,000)
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static int rank, ranks;

static void nap(long us) {
  struct timespec t = {0, us * 1000};
  nanosleep(&t, 0);
}
static void wait_all(MPI_Request* q, int k, int naps) {
  int done = 0;
  for (long spins = 0; !done; ++spins) {
    MPI_Testall(k, q, &done, MPI_STATUSES_IGNORE);
    if (!done && naps && spins > 200) nap(50);
  }
}
static void ring(float* a, size_t n, float* tmp) {
  const int right = (rank + 1) % ranks, left = (rank + ranks - 1) % ranks;
  const size_t cs = (n + ranks - 1) / ranks;
#define LO(c) ((size_t)(c) * cs < n ? (size_t)(c) * cs : n)
#define HI(c) ((size_t)((c) + 1) * cs < n ? (size_t)((c) + 1) * cs : n)
  for (int s = 0; s < ranks - 1; s++) {
    const int sc = (rank - s + ranks) % ranks, rc = (rank - s - 1 + ranks) % ranks;
    MPI_Request q[2];
    MPI_Irecv(tmp, (int)(HI(rc) - LO(rc)), MPI_FLOAT, left, 1, MPI_COMM_WORLD, &q[0]);
    MPI_Isend(a + LO(sc), (int)(HI(sc) - LO(sc)), MPI_FLOAT, right, 1, MPI_COMM_WORLD, &q[1]);
    wait_all(q, 2, 0);
    float* d = a + LO(rc);
    for (size_t i = 0, m = HI(rc) - LO(rc); i < m; i++) d[i] += tmp[i];
  }
  for (int s = 0; s < ranks - 1; s++) {
    const int sc = (rank + 1 - s + ranks) % ranks, rc = (rank - s + ranks) % ranks;
    MPI_Request q[2];
    MPI_Irecv(a + LO(rc), (int)(HI(rc) - LO(rc)), MPI_FLOAT, left, 2, MPI_COMM_WORLD, &q[0]);
    MPI_Isend(a + LO(sc), (int)(HI(sc) - LO(sc)), MPI_FLOAT, right, 2, MPI_COMM_WORLD, &q[1]);
    wait_all(q, 2, 0);
  }
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const size_t n = argc > 1 ? (size_t)atol(argv[1]) : 2130000;
  if (n < (size_t)ranks) {
    if (rank == 0) fprintf(stderr, "mpi_allreduce: the size (%s) must be a number of floats, at least the ranks (%d)\n", argv[1], ranks);
    MPI_Finalize();
    return 2;
  }
  float* a = malloc(n * sizeof *a);
  float* tmp = malloc(n * sizeof *tmp);
  const char* names[] = {"MPI_Allreduce (blocking)", "MPI_Iallreduce, polled", "MPI_Iallreduce, polled, 50 us naps",
                         "ring on MPI_Isend/Irecv", "(refilling the buffer alone)"};
  const int iters = 50;
  for (int mode = 0; mode < 5; mode++) {
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime();
    const clock_t c0 = clock();
    for (int it = 0; it < iters; it++) {
      for (size_t i = 0; i < n; i++) a[i] = (float)(rank + 1);
      MPI_Request q;
      if (mode == 0) MPI_Allreduce(MPI_IN_PLACE, a, (int)n, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
      if (mode == 1 || mode == 2) {
        MPI_Iallreduce(MPI_IN_PLACE, a, (int)n, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD, &q);
        wait_all(&q, 1, mode == 2);
      }
      if (mode == 3) ring(a, n, tmp);
      const float want = (float)(ranks * (ranks + 1) / 2);
      if (mode < 4 && (a[0] != want || a[n - 1] != want || a[n / 2] != want)) printf("rank %d: wrong sum %g\n", rank, a[0]);
    }
    const double wall = (MPI_Wtime() - t0) / iters * 1e3, cpu = (double)(clock() - c0) / CLOCKS_PER_SEC / iters * 1e3;
    if (rank == 0) printf("%-38s %6.2f ms wall, %6.2f ms CPU a call (the refill included)\n", names[mode], wall, cpu);
  }
  MPI_Finalize();
  return 0;
}
