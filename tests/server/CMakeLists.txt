# test_server: starts real sigparam-server processes on loopback ports and talks to them through the
# generated gRPC stubs (not the SDK), so it can send malformed streams (server_test.cpp), and checks
# tenancy on both stores (tenancy_test.cpp); the store suite on SQLite and on a real PostgreSQL 15
# each test starts (store_test.cpp, postgres_process.h); the SQLite store on database files earlier
# servers wrote (sqlite_job_store_test.cpp).
add_executable(test_server server_test.cpp sqlite_job_store_test.cpp store_test.cpp tenancy_test.cpp)
target_link_libraries(test_server PRIVATE sigparam_server_lib SQLite::SQLite3 PkgConfig::PQXX gRPC::grpc++
                      GTest::gtest_main)
target_include_directories(test_server PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(test_server PRIVATE
  SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}"
  SIGPARAM_SERVER_PATH="$<TARGET_FILE:sigparam-server>")
add_dependencies(test_server sigparam-server)
gtest_discover_tests(test_server DISCOVERY_TIMEOUT 120 PROPERTIES LABELS server TIMEOUT 120)

# test_farm: three replicas on one PostgreSQL through the C++ SDK (farm_test.cpp): 60 jobs equal to
# local bakes, kill -9 of a replica, PostgreSQL restarted under load; health through a burst of 30
# clients on one server. Label `farm`.
add_executable(test_farm farm_test.cpp)
target_link_libraries(test_farm PRIVATE sigparam_client sigparam_core PkgConfig::PQXX nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_include_directories(test_farm PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(test_farm PRIVATE
  SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}"
  SIGPARAM_SERVER_PATH="$<TARGET_FILE:sigparam-server>"
  SIGPARAM_CLI_PATH="$<TARGET_FILE:sigparam>")
add_dependencies(test_farm sigparam-server sigparam)
gtest_discover_tests(test_farm DISCOVERY_TIMEOUT 120 PROPERTIES LABELS farm TIMEOUT 300)

# farm_bench: jobs per second of 1, 2, 3 replicas and the store's cost per job on SQLite and
# PostgreSQL (docs/BENCHMARKS.md, "The farm"); a command that prints numbers, not a test.
add_executable(farm_bench farm_bench.cpp)
target_link_libraries(farm_bench PRIVATE sigparam_server_lib gRPC::grpc++)
target_include_directories(farm_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(farm_bench PRIVATE
  SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}"
  SIGPARAM_SERVER_PATH="$<TARGET_FILE:sigparam-server>")
add_dependencies(farm_bench sigparam-server)
