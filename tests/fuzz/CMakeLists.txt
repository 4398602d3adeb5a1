# Fuzz targets (issue #16, docs/fuzzing.md): one per reader of untrusted input. In the ordinary
# build each target links standalone_main.cpp and ctest runs its seed corpus and its regression
# inputs once each (fuzz_corpus.<name>, label unit). With -DESS_FUZZ=ON (clang, scripts/fuzz)
# each links libFuzzer, every target of the project is built with ASan + UBSan, and ctest runs
# each target for $ESS_FUZZ_SECONDS (default 5) of mutation (fuzz.<name>, label fuzz).

# ess_add_fuzz(NAME DEPS ...): build/fuzz/fuzz_<name> from targets/<name>.cpp.
function(ess_add_fuzz name)
  cmake_parse_arguments(F "" "" "DEPS" ${ARGN})
  set(exe fuzz_${name})
  if(ESS_FUZZ)
    add_executable(${exe} targets/${name}.cpp)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${exe} targets/${name}.cpp standalone_main.cpp)
  endif()
  target_link_libraries(${exe} PRIVATE ${F_DEPS})
  ess_target_defaults(${exe})
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  add_dependencies(fuzz_all ${exe})
  set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  if(ESS_FUZZ)
    add_test(NAME fuzz.${name}
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-target $<TARGET_FILE:${exe}> ${PROJECT_BINARY_DIR}/fuzz/work/${name} ${inputs})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 3600)
  else()
    add_test(NAME fuzz_corpus.${name} COMMAND ${exe} ${inputs})
    set_tests_properties(fuzz_corpus.${name} PROPERTIES LABELS unit TIMEOUT 120)
  endif()
endfunction()

add_custom_target(fuzz_all)
ess_add_fuzz(layout DEPS ess::world)
ess_add_fuzz(world_ini DEPS ess::io)
ess_add_fuzz(params DEPS ess::common ess::world)
ess_add_fuzz(mesh DEPS ess::io)
ess_add_fuzz(cloud DEPS ess::io)
ess_add_fuzz(scan DEPS ess::io)
ess_add_fuzz(lcm DEPS ess::bridge)

if(NOT ESS_FUZZ)
  # Writes the binary seeds of corpus/ again (docs/fuzzing.md); not run by the tests.
  add_executable(ess-fuzz-seeds make_seeds.cpp)
  target_link_libraries(ess-fuzz-seeds PRIVATE ess::bridge ess::io)
  ess_target_defaults(ess-fuzz-seeds)
  set_target_properties(ess-fuzz-seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endif()
