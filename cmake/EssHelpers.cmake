# Shared target settings: C++17 and warnings per target, never global flags.

function(ess_target_defaults target)
  target_compile_features(${target} PUBLIC cxx_std_17)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
  if(ESS_ASAN)
    target_compile_options(${target} PRIVATE -fsanitize=address -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address)
  endif()
  if(ESS_UBSAN)
    target_compile_options(${target} PRIVATE -fsanitize=undefined)
    target_link_options(${target} PRIVATE -fsanitize=undefined)
  endif()
  if(ESS_FUZZ)
    # libFuzzer's coverage in every module; undefined behaviour aborts (a crash libFuzzer keeps).
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
      -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# ess_add_module(NAME SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...): library ess_<name>, alias ess::<name>.
function(ess_add_module name)
  cmake_parse_arguments(M "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(ess_${name} STATIC ${M_SOURCES})
  add_library(ess::${name} ALIAS ess_${name})
  target_include_directories(ess_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(ess_${name} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  set_target_properties(ess_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  ess_target_defaults(ess_${name})
endfunction()

# ess_add_app(NAME SOURCES ... DEPS ...): executable build/bin/ess-<name>.
function(ess_add_app name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(ess-${name} ${A_SOURCES})
  target_link_libraries(ess-${name} PRIVATE ${A_DEPS})
  ess_target_defaults(ess-${name})
endfunction()

# ess_add_gtest(NAME SOURCES ... DEPS ... LABELS ...): one gtest binary, tests discovered with labels.
function(ess_add_gtest name)
  cmake_parse_arguments(T "" "TIMEOUT;SLOW_FILTER" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_DEPS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    ESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ESS_BIN_DIR="${PROJECT_BINARY_DIR}/bin")
  ess_target_defaults(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  if(T_SLOW_FILTER)
    # Tests matching SLOW_FILTER (a gtest pattern) get the label `slow` instead of LABELS.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${T_SLOW_FILTER}"
      PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${T_SLOW_FILTER}"
      PROPERTIES LABELS "slow" TIMEOUT ${T_TIMEOUT})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
      PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT})
  endif()
endfunction()
