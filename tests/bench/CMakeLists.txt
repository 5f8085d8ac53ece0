# sigparam_bench: the Google Benchmark suite, at build/ (docs/BENCHMARKS.md names build/sigparam_bench).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
file(GLOB SIGPARAM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(sigparam_bench ${SIGPARAM_BENCH_SOURCES})
target_link_libraries(sigparam_bench PRIVATE sigparam_core benchmark::benchmark nlohmann_json::nlohmann_json)
target_compile_definitions(sigparam_bench PRIVATE SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}")
