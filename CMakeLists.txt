cmake_minimum_required(VERSION 3.22)
project(sigparam VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SIGPARAM_BUILD_TESTS "Build the tests" ON)
option(SIGPARAM_BUILD_BENCH "Build the benchmarks" ON)
option(SIGPARAM_BUILD_EXAMPLES "Build the example tools of examples/" ON)
option(SIGPARAM_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)


find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)

# ---------------------------------------------------------------------------- core
# One library; sources are all .cpp files under core/src/<area>/.
file(GLOB SIGPARAM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/src/*/*.cpp)
add_library(sigparam_core STATIC ${SIGPARAM_CORE_SOURCES})
target_include_directories(sigparam_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/core/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(sigparam_core
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE CGAL::CGAL TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json PNG::PNG)
target_compile_options(sigparam_core PRIVATE -Wall -Wextra -Wno-unused-parameter)
# CGAL emits a warning when compiled in Release without this; we always build with NDEBUG there.
target_compile_definitions(sigparam_core PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK=ON)

# ---------------------------------------------------------------------------- CLI
file(GLOB SIGPARAM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/client/cli/*.cpp)
add_executable(sigparam ${SIGPARAM_CLI_SOURCES})
target_link_libraries(sigparam PRIVATE sigparam_core CLI11::CLI11 nlohmann_json::nlohmann_json)

# ---------------------------------------------------------------------------- examples
if(SIGPARAM_BUILD_EXAMPLES)
  add_executable(sigparam_smooth_signal examples/smooth_signal.cpp)
  target_link_libraries(sigparam_smooth_signal PRIVATE sigparam_core)
endif()

# ---------------------------------------------------------------------------- tests
if(SIGPARAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  set(SIGPARAM_TEST_DATA_DIR ${CMAKE_SOURCE_DIR}/tests/data)
  # One test executable per directory tests/core/<area>/.
  file(GLOB SIGPARAM_CORE_TEST_DIRS LIST_DIRECTORIES true ${CMAKE_SOURCE_DIR}/tests/core/*)
  foreach(dir ${SIGPARAM_CORE_TEST_DIRS})
    if(IS_DIRECTORY ${dir})
      get_filename_component(area ${dir} NAME)
      file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cpp)
      if(srcs)
        add_executable(test_core_${area} ${srcs})
        target_link_libraries(test_core_${area} PRIVATE sigparam_core GTest::gtest_main
                              nlohmann_json::nlohmann_json)
        target_include_directories(test_core_${area} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
        target_compile_definitions(test_core_${area} PRIVATE
          SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}"
          SIGPARAM_CLI_PATH="$<TARGET_FILE:sigparam>")
        add_dependencies(test_core_${area} sigparam)
        gtest_discover_tests(test_core_${area} DISCOVERY_TIMEOUT 120
                             PROPERTIES LABELS core)
      endif()
    endif()
  endforeach()
  file(GLOB SIGPARAM_E2E_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/e2e/*.cpp)
  if(SIGPARAM_E2E_TESTS)
    add_executable(test_e2e ${SIGPARAM_E2E_TESTS})
    target_link_libraries(test_e2e PRIVATE sigparam_core GTest::gtest_main nlohmann_json::nlohmann_json)
    target_include_directories(test_e2e PRIVATE ${CMAKE_SOURCE_DIR}/tests)
    target_compile_definitions(test_e2e PRIVATE
      SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}"
      SIGPARAM_CLI_PATH="$<TARGET_FILE:sigparam>")
    add_dependencies(test_e2e sigparam)
    gtest_discover_tests(test_e2e DISCOVERY_TIMEOUT 120 PROPERTIES LABELS e2e)
  endif()
endif()

# ---------------------------------------------------------------------------- benchmarks
if(SIGPARAM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB SIGPARAM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/bench/*.cpp)
  if(SIGPARAM_BENCH_SOURCES)
    add_executable(sigparam_bench ${SIGPARAM_BENCH_SOURCES})
    target_link_libraries(sigparam_bench PRIVATE sigparam_core benchmark::benchmark
                          nlohmann_json::nlohmann_json)
    target_compile_definitions(sigparam_bench PRIVATE SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}")
  endif()
endif()

# ---------------------------------------------------------------------------- fuzzers
if(SIGPARAM_BUILD_FUZZERS)
  file(GLOB SIGPARAM_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/fuzz/*.cpp)
  foreach(src ${SIGPARAM_FUZZ_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE sigparam_core)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()

# ---------------------------------------------------------------------------- service
option(SIGPARAM_BUILD_SERVICE "Build the gRPC server, the client SDK and the remote CLI" ON)
if(SIGPARAM_BUILD_SERVICE)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
endif()
add_subdirectory(tests/deploy)
