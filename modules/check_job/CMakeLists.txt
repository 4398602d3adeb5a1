# The installation check as a job (ess-check, ess-bench): input files, the result as a value, one
# writer per report file, the pictures. The algorithm is ess::check (pure); files live here.
ess_add_module(check_job
  SOURCES src/check_params.cpp src/check_inputs.cpp src/check_job.cpp src/check_report.cpp src/thesis_reference.cpp
          src/check_pictures.cpp src/document.cpp
  PUBLIC_DEPS ess::check ess::io ess::world ess::common
  PRIVATE_DEPS ess::draw opencv_core opencv_imgproc opencv_imgcodecs)
