# The robot mission's report (ess-report): what the LCM log of a mission says (paths, states,
# contacts, scans), evaluated against the simulator's truth, with the planner's, the
# registration's and the check's outputs, as report.md / report.html with pictures.
ess_add_module(mission_report
  SOURCES src/mission_log.cpp src/mission_report.cpp src/mission_audit.cpp
  PUBLIC_DEPS ess::pipeline ess::io ess::common
  PRIVATE_DEPS ess::check_job ess::bridge ess::msgs ess::draw ess::ess ess::raycast ess::world opencv_core opencv_imgproc opencv_imgcodecs)
