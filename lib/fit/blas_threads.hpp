#pragma once
// OpenBLAS's worker threads, which a fit never needs.
//
// The fits call no BLAS (Ceres' dense path and the covariance are Eigen, GSL brings its own
// CBLAS), but the process loads OpenBLAS because CHOLMOD/SPQR link it, and a pthreads build
// of OpenBLAS starts its worker pool when it is loaded: each worker busy-waits (sched_yield)
// for about 2^28 TSC cycles (~0.1 s) before it sleeps. On an idle core that doubles the
// process CPU time of a short command such as `graincal fit` (the issue-3 "second thread").
//
// release_idle_blas_threads() stops that pool through OpenBLAS's own shutdown entry
// (blas_thread_shutdown_, the one its fork handler uses), looked up at run time so nothing
// links against OpenBLAS. OpenBLAS re-creates the pool, full size, on the next threaded BLAS
// call (exec_blas_async re-initialises it when it is down), so CHOLMOD in the DEM and G_max
// paths keeps its threads. Call it where no other thread is inside BLAS: graincal's main()
// calls it before every command, bench_fit and bench_diagnosis at their start. Returns false when no OpenBLAS with that entry is loaded (nothing to do).
namespace graincal::fit {

bool release_idle_blas_threads();

}  // namespace graincal::fit
