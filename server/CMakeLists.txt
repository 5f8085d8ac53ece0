# sigparam-server: thin gRPC handlers over a service layer (the job API, the upload path, the
# runner's workers and leases, the watch hub, maintenance) on one store (SqlStore) with two
# backends: SQLite + a blob directory for one node, PostgreSQL (libpqxx) for a farm.
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET GLOBAL libpqxx)  # Debian libpqxx-dev (6.4), with libpq

add_library(sigparam_server_lib STATIC
  src/auth.cpp src/blob_store.cpp src/convert.cpp src/io_pool.cpp src/job_service.cpp src/log.cpp
  src/maintenance.cpp src/metrics.cpp src/postgres_store.cpp src/rpc_service.cpp src/runner.cpp src/sql.cpp
  src/sql_store.cpp src/sqlite_store.cpp src/uploads.cpp src/watch_hub.cpp)
target_include_directories(sigparam_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(sigparam_server_lib
  PUBLIC sigparam_core sigparam_proto_convert gRPC::grpc++ spdlog::spdlog
  PRIVATE prometheus-cpp::pull SQLite::SQLite3 PkgConfig::PQXX nlohmann_json::nlohmann_json)
target_compile_options(sigparam_server_lib PRIVATE -Wall -Wextra -Wno-unused-parameter)

add_executable(sigparam-server src/main.cpp)
target_link_libraries(sigparam-server PRIVATE sigparam_server_lib gRPC::grpc++_reflection CLI11::CLI11)
install(TARGETS sigparam-server RUNTIME DESTINATION bin)
