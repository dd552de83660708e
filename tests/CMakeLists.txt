# One test executable per folder under tests/ (tests/<module>/*.cpp -> test_<module>), discovered by CTest.
# Shared helpers for tests live in tests/support.
include(GoogleTest)
file(GLOB support_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(eti_test_support STATIC ${support_sources} ${PROJECT_SOURCE_DIR}/cmake/empty_module.cpp)
target_include_directories(eti_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(eti_test_support PUBLIC eti_schema eti_common GTest::gtest GTest::gmock PRIVATE eti_build_flags)

file(GLOB test_folders LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(folder ${test_folders})
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${folder} OR folder STREQUAL "support")
    continue()
  endif()
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT sources)
    continue()
  endif()
  add_executable(test_${folder} ${sources})
  # A test folder links only its own module (tests/<m>/ -> eti_<m>), so one module's work in progress never blocks
  # another's tests. A folder may name more in tests/<m>/deps.txt (one target per line).
  set(extra_deps "")
  if(TARGET eti_${folder})
    list(APPEND extra_deps eti_${folder})
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/deps.txt)
    file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/deps.txt listed_deps)
    list(APPEND extra_deps ${listed_deps})
  endif()
  target_link_libraries(test_${folder} PRIVATE eti_test_support ${extra_deps} GTest::gtest_main eti_build_flags)
  target_compile_definitions(test_${folder} PRIVATE ETI_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    ETI_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set(test_environment "")
  if(ETI_SANITIZE AND folder STREQUAL "replay")
    # Mesa's llvmpipe keeps JIT-allocated memory whose stacks cannot be unwound, so LeakSanitizer cannot tell it
    # from ours; the GL tests keep every other sanitizer check.
    set(test_environment "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endif()
  gtest_discover_tests(test_${folder} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${folder} ENVIRONMENT "${test_environment}")
endforeach()

# The CLI tests and the long suite (tests/long: recorded cohorts, `ctest --preset long`) run the real `eti` binary.
foreach(cli_test test_cli test_long)
  if(TARGET ${cli_test})
    add_dependencies(${cli_test} eti)
    target_compile_definitions(${cli_test} PRIVATE ETI_EXECUTABLE="$<TARGET_FILE:eti>")
  endif()
endforeach()

# Code style: every tracked C++ file matches .clang-format (scripts/check-format.sh names the ones that do not).
find_program(ETI_CLANG_FORMAT clang-format)
if(ETI_CLANG_FORMAT)
  add_test(NAME style.clang_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format.sh)
  set_tests_properties(style.clang_format PROPERTIES LABELS style)
endif()

# Function length: no production function over 80 lines unless scripts/function-length-exceptions.txt names it.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  add_test(NAME style.function_lengths
           COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/function-lengths.py
                   --allow ${PROJECT_SOURCE_DIR}/scripts/function-length-exceptions.txt)
  set_tests_properties(style.function_lengths PROPERTIES LABELS style)
  # Public headers: no module but common/ shows HDF5, Bullet or nlohmann/json (or hid_t / hsize_t) to its users. The
  # second test runs the check on a header that leaks all three kinds and passes only when each is reported.
  add_test(NAME style.public_headers COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/public-headers.py)
  add_test(NAME style.public_headers_refuses_a_leak
           COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/public-headers.py --root
                   ${CMAKE_CURRENT_SOURCE_DIR}/data/public-headers)
  set_tests_properties(style.public_headers style.public_headers_refuses_a_leak PROPERTIES LABELS style)
  set_tests_properties(
    style.public_headers_refuses_a_leak
    PROPERTIES PASS_REGULAR_EXPRESSION
               "includes btBulletDynamicsCommon.h.*includes hdf5.h.*includes nlohmann/json.hpp.*names hid_t.*4 third-party leaks")
endif()
