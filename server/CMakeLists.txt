# sigparam-server: thin gRPC handlers over a service layer (job queue, SQLite job store,
# content-addressed blobs, limits, auth, metrics) that runs the core's bake.
add_library(sigparam_server_lib STATIC
  src/auth.cpp src/blob_store.cpp src/convert.cpp src/job_service.cpp src/metrics.cpp
  src/rpc_service.cpp src/sqlite_job_store.cpp)
target_include_directories(sigparam_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(sigparam_server_lib
  PUBLIC sigparam_core sigparam_proto_convert gRPC::grpc++ spdlog::spdlog
  PRIVATE prometheus-cpp::pull SQLite::SQLite3 nlohmann_json::nlohmann_json)
target_compile_options(sigparam_server_lib PRIVATE -Wall -Wextra -Wno-unused-parameter)

add_executable(sigparam-server src/main.cpp)
target_link_libraries(sigparam-server PRIVATE sigparam_server_lib gRPC::grpc++_reflection CLI11::CLI11)
install(TARGETS sigparam-server RUNTIME DESTINATION bin)
