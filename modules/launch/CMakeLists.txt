# ess-launch's logic: the deployment model (the deploy file read in src/deploy_file.cpp only, the
# variables, the start order) and the process supervisor (fork/exec in process groups, line logs,
# respawn with back-off, heartbeat watch, lcm-logger, ordered stop). apps/ess-launch wires it.
ess_add_module(launch
  SOURCES src/deployment.cpp src/deploy_file.cpp src/process.cpp src/supervisor.cpp
  PUBLIC_DEPS ess::nodes ess::common
  PRIVATE_DEPS ess::msgs ess::io)
