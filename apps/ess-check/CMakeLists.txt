# The job behind ess-check as a library (the app and ess-bench use it), and the thin main.
add_library(ess_check_job STATIC check_job.cpp pictures.cpp)
add_library(ess::check_job ALIAS ess_check_job)
target_include_directories(ess_check_job PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ess_check_job PUBLIC ess::check ess::io ess::world ess::common
  PRIVATE mrpt::config opencv_core opencv_imgproc opencv_imgcodecs)
ess_target_defaults(ess_check_job)
ess_add_app(check SOURCES main.cpp DEPS ess::check_job ess::common)
