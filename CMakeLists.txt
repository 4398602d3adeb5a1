cmake_minimum_required(VERSION 3.22)
project(ess VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Exploration by Static Scans: autonomous 3D scanning of factory halls")

option(ESS_BUILD_TESTS "Build the gtest suite" ON)
option(ESS_BUILD_APPS "Build the ess-* executables" ON)
option(ESS_ASAN "Build with AddressSanitizer" OFF)
option(ESS_UBSAN "Build with UndefinedBehaviorSanitizer" OFF)
# The libFuzzer build (scripts/fuzz, docs/fuzzing.md): clang, every target with ASan + UBSan and
# libFuzzer's coverage, only the fuzz targets of tests/fuzz (no gtest suite).
option(ESS_FUZZ "Build the libFuzzer targets of tests/fuzz (clang)" OFF)
if(ESS_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ESS_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++, as scripts/fuzz does")
endif()

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  message(STATUS "No build type given: using RelWithDebInfo (pass -DCMAKE_BUILD_TYPE to change)")
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(EssHelpers)
include(EssDependencies)

add_subdirectory(modules)
if(ESS_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(ESS_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
elseif(ESS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
