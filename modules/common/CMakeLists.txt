ess_add_module(common
  SOURCES src/log.cpp src/progress.cpp src/cli.cpp src/params.cpp src/rng.cpp
  PUBLIC_DEPS Threads::Threads)
