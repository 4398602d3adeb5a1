# ess-slam links ess::render for the marker files and the tag detector (libapriltag; no EGL is used).
if(TARGET ess::render)
  ess_add_app(slam SOURCES main.cpp DEPS ess::nodes ess::render ess::io ess::common)
endif()
