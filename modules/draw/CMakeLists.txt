# Drawing helpers shared by the PNG pictures (pipeline, check job): text that fits its picture.
ess_add_module(draw
  SOURCES src/text.cpp
  PUBLIC_DEPS opencv_core opencv_imgproc)
