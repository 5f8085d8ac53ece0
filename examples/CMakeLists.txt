# The example tools, at build/ (docs/RESULTS.md names build/sigparam_smooth_signal).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
add_executable(sigparam_smooth_signal smooth_signal.cpp)
target_link_libraries(sigparam_smooth_signal PRIVATE sigparam_core)
