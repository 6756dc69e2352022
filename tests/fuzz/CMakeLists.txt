# Fuzz targets (docs/fuzzing.md): one LLVMFuzzerTestOneInput per input surface, in every build.
#  - RGMT_FUZZ=ON (clang): linked with libFuzzer (ASan + UBSan); ctest's Fuzz.<t>.Smoke fuzzes
#    each for RGMT_FUZZ_SMOKE_SECONDS from its seeds, new inputs kept in build/fuzz/work/<t>;
#    tests/bench/fuzz_bench.sh runs them longer.
#  - otherwise: linked with replay_main.cc; ctest's Fuzz.<t>.Replay runs the seed corpus and
#    every regression input (a crash found once stays fixed).
set(fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set(fuzz_regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions)
set(fuzz_out ${CMAKE_BINARY_DIR}/fuzz)
add_custom_target(fuzz_targets)

function(rgmt_fuzz name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  set(target fuzz_${name})
  if(RGMT_FUZZ)
    add_executable(${target} ${name}_fuzz.cc)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${target} ${name}_fuzz.cc replay_main.cc)
  endif()
  target_link_libraries(${target} PRIVATE ${F_LIBS})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${fuzz_out})
  add_dependencies(fuzz_targets ${target})
  set(inputs ${fuzz_corpus}/${name})
  if(EXISTS ${fuzz_regressions}/${name})
    list(APPEND inputs ${fuzz_regressions}/${name})
  endif()
  if(RGMT_FUZZ)
    add_test(NAME Fuzz.${name}.Smoke
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_run.sh $<TARGET_FILE:${target}> ${fuzz_out}/work/${name}
                     -max_total_time=${RGMT_FUZZ_SMOKE_SECONDS} ${inputs})
    set_tests_properties(Fuzz.${name}.Smoke PROPERTIES LABELS fuzz TIMEOUT 300)
  else()
    add_test(NAME Fuzz.${name}.Replay COMMAND ${target} ${inputs})
    set_tests_properties(Fuzz.${name}.Replay PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
endfunction()

rgmt_fuzz(motion_csv LIBS rgmt::motion)
rgmt_fuzz(motion_library LIBS rgmt::motion)
rgmt_fuzz(config LIBS rgmt::config protobuf::libprotobuf)
rgmt_fuzz(weights LIBS rgmt::nn)
rgmt_fuzz(wire LIBS rgmt::protocol rgmt::bus)
rgmt_fuzz(run_db LIBS rgmt::store)
rgmt_fuzz(reference_stream LIBS rgmt::reference)
rgmt_fuzz(metrics_csv LIBS rgmt::metrics_log rgmt::util)
rgmt_fuzz(flags LIBS rgmt::protocol rgmt::config protobuf::libprotobuf)

if(NOT RGMT_FUZZ)
  add_executable(fuzz_make_seeds make_seeds.cc)
  target_link_libraries(fuzz_make_seeds PRIVATE rgmt::motion rgmt::config rgmt::nn rgmt::protocol rgmt::store)
  target_compile_definitions(fuzz_make_seeds PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${fuzz_out})
endif()
