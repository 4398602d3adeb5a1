# App-level jobs that tie the cores to files: world generation, disturbance, pictures.
ess_add_module(pipeline
  SOURCES src/world_generate.cpp src/world_disturb.cpp src/pictures.cpp src/params.cpp src/pk_plan.cpp src/offline.cpp
          src/offline_robot.cpp src/sweep.cpp src/world_jobs.cpp
  PUBLIC_DEPS ess::localization ess::mission ess::sim ess::ess ess::raycast ess::io ess::world ess::common
  PRIVATE_DEPS ess::draw ess::octomap opencv_core opencv_imgproc opencv_imgcodecs)
