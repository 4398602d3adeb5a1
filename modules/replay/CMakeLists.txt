# Dataset replay (issue #16 item 1, ess-replay): a recorded mission's LCM log through ess-slam's
# core and ess-planner's node in lockstep over memq://, the outputs against golden ones, and the
# recording's trimming. A job module: it reads the dataset's files.
ess_add_module(replay
  SOURCES src/replay.cpp
  PUBLIC_DEPS ess::common
  PRIVATE_DEPS ess::check_job ess::nodes ess::pipeline ess::localization ess::bridge ess::msgs ess::io)
