# sigparam_bench: the Google Benchmark suite, at build/ (docs/BENCHMARKS.md names build/sigparam_bench).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
file(GLOB SIGPARAM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SIGPARAM_BENCH_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/make_models.cpp)
add_executable(sigparam_bench ${SIGPARAM_BENCH_SOURCES})
target_link_libraries(sigparam_bench PRIVATE sigparam_core benchmark::benchmark nlohmann_json::nlohmann_json)
target_compile_definitions(sigparam_bench PRIVATE SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}")

# sigparam_bench_models: Loop-subdivided inputs of the scaling benchmark (scripts/bench-scaling.sh).
add_executable(sigparam_bench_models make_models.cpp)
target_link_libraries(sigparam_bench_models PRIVATE sigparam_core CGAL::CGAL)
target_compile_definitions(sigparam_bench_models PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK=ON)
