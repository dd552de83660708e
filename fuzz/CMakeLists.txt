# Fuzz targets for every reader of outside data (fuzz/README.md). Each targets/<name>.cpp defines
# LLVMFuzzerTestOneInput and is linked twice: with libFuzzer as fuzz_<name> (ETI_FUZZ, the `fuzz` preset, run by
# scripts/fuzz.sh), and with replay_main.cpp as fuzz_replay_<name>, which the test suite runs on the committed
# corpus/<name>/ and regressions/<name>/ (Fuzz.Replay.<name>, in the Release and the sanitizer pass).
add_library(eti_fuzz_support STATIC fuzz_support.cpp)
target_include_directories(eti_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(eti_fuzz_support PRIVATE fmt::fmt eti_build_flags)

if(ETI_FUZZ)
  add_custom_target(fuzzers)
  # The recorder's two input readers alone: the whole eti_recorder (the record loop, the log writer, the simulator
  # below it) is slow to build under the sanitizers and holds C++20 that clang 14 lacks (a structured binding
  # captured by a lambda in trial_log_writer.cpp). The test build's replayers link eti_recorder itself.
  find_package(OpenIGTLink REQUIRED PATHS /usr/lib/openigtlink)
  add_library(eti_fuzz_recorder_input STATIC ${PROJECT_SOURCE_DIR}/recorder/src/device_stream_csv.cpp
                                             ${PROJECT_SOURCE_DIR}/recorder/src/igtl_decode.cpp)
  target_include_directories(eti_fuzz_recorder_input PUBLIC ${PROJECT_SOURCE_DIR}/recorder/include)
  target_include_directories(eti_fuzz_recorder_input SYSTEM PRIVATE ${OpenIGTLink_INCLUDE_DIRS})
  target_link_directories(eti_fuzz_recorder_input PUBLIC ${OpenIGTLink_LIBRARY_DIRS})
  target_link_libraries(eti_fuzz_recorder_input PUBLIC eti_common PRIVATE ${OpenIGTLink_LIBRARIES} Eigen3::Eigen
                                                                          eti_build_flags)
  set(recorder_input eti_fuzz_recorder_input)
else()
  set(recorder_input eti_recorder)
endif()

function(eti_fuzz_target name)
  set(source ${CMAKE_CURRENT_SOURCE_DIR}/targets/${name}.cpp)
  if(ETI_FUZZ)
    add_executable(fuzz_${name} ${source})
    target_link_libraries(fuzz_${name} PRIVATE eti_fuzz_support ${ARGN} eti_build_flags)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzzers fuzz_${name})
  endif()
  if(ETI_BUILD_TESTS)
    add_executable(fuzz_replay_${name} ${source} replay_main.cpp)
    target_link_libraries(fuzz_replay_${name} PRIVATE eti_fuzz_support ${ARGN} eti_build_flags)
    add_test(NAME Fuzz.Replay.${name} COMMAND fuzz_replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                                              ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    set_tests_properties(Fuzz.Replay.${name} PROPERTIES LABELS fuzz TIMEOUT 120 ENVIRONMENT
                         "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
  endif()
endfunction()

eti_fuzz_target(scene_json eti_schema eti_airway)
eti_fuzz_target(mesh_stl eti_geometry)
eti_fuzz_target(mesh_ply eti_geometry)
eti_fuzz_target(mesh_obj eti_geometry)
eti_fuzz_target(features_csv eti_features eti_scoring)
eti_fuzz_target(ratings_csv eti_cohort eti_scoring)
eti_fuzz_target(model_json eti_scoring)
eti_fuzz_target(device_stream_csv ${recorder_input})
eti_fuzz_target(calibration_csv eti_interaction)
eti_fuzz_target(igtl_messages ${recorder_input})
eti_fuzz_target(trial_log eti_schema eti_features)

if(ETI_BUILD_TESTS)
  # The replayer itself must fail when it is given nothing to replay (a wrong path is not a pass).
  add_test(NAME Fuzz.ReplayFailsWithoutInputs COMMAND fuzz_replay_device_stream_csv
                                                      ${CMAKE_CURRENT_SOURCE_DIR}/regressions/no-such-target)
  set_tests_properties(Fuzz.ReplayFailsWithoutInputs PROPERTIES LABELS fuzz WILL_FAIL TRUE)
endif()
