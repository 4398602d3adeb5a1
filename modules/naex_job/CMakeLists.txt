# The Naex-like baseline as a job (issue #15 item 3): the simulated robot flown in-process over
# memq:// (HuskySim, RendererNode, SlamNode, NavNode, NaexNode; the simulation clock as fast as
# possible) through a world, its run directory (the 2 cm map as PCD in the hall frame, the
# trajectories, the path over the plan, summary.json), then the installation check on that map.
ess_add_module(naex_job
  SOURCES src/naex_job.cpp
  PUBLIC_DEPS ess::nodes ess::check_job ess::common
  PRIVATE_DEPS ess::io ess::sim ess::sensors ess::localization opencv_core opencv_imgproc opencv_imgcodecs)
