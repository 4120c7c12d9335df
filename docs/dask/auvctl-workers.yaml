# Dask configuration for the workers of an auvctl campaign or sweep:
#   DASK_CONFIG=docs/dask dask worker tcp://HOST:8786 --nworkers 2 --nthreads 1
# Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in the worker processes it starts; setting it
# fixes glibc's mmap threshold (mallopt(3)), and a sweep point's numpy work then takes 1.2-1.4x
# as long as on a local worker (benchmarks/bench_sweep_executors.py). null leaves it unset
# (distributed.nanny: "a value of None unsets the variable"); the one-thread BLAS variables stay.
distributed:
  nanny:
    pre-spawn-environ:
      MALLOC_TRIM_THRESHOLD_: null
