# ess-trial needs the camera (ess::render: CFBORender over EGL) and the tag detector.
if(TARGET ess::render)
  ess_add_app(trial SOURCES main.cpp DEPS ess::nodes ess::render ess::io ess::common)
endif()
