# The scan registration as a job (ess-register, ess-bench): the scans of a run and the prior world
# in, registered poses (poses.csv), the report (report.md / report.html), the picture of the links
# over the floor plan (links.png) and summary.json out. The algorithm is ess::registration (pure).
ess_add_module(register_job
  SOURCES src/register_params.cpp src/register_job.cpp src/register_report.cpp src/register_picture.cpp
  PUBLIC_DEPS ess::registration ess::world ess::common
  PRIVATE_DEPS ess::check_job ess::io ess::draw opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
