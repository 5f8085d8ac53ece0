# test_client: the C++ SDK and the CLI's remote commands against real sigparam-server processes on
# loopback ports, and the installed CMake package built into a separate consumer project.
add_executable(test_client client_test.cpp)
target_link_libraries(test_client PRIVATE sigparam_client sigparam_core GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_include_directories(test_client PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(test_client PRIVATE
  SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}"
  SIGPARAM_GLTF_ASSETS_DIR="${SIGPARAM_GLTF_ASSETS_DIR}"
  SIGPARAM_SERVER_PATH="$<TARGET_FILE:sigparam-server>"
  SIGPARAM_CLI_PATH="$<TARGET_FILE:sigparam>"
  SIGPARAM_BUILD_DIR="${CMAKE_BINARY_DIR}"
  SIGPARAM_CONSUMER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/consumer"
  SIGPARAM_CMAKE_COMMAND="${CMAKE_COMMAND}")
add_dependencies(test_client sigparam-server sigparam)
gtest_discover_tests(test_client DISCOVERY_TIMEOUT 120 PROPERTIES LABELS client TIMEOUT 180
  FIXTURES_REQUIRED gltf_assets)

# The Python client (Debian's python3-grpcio and python3-protobuf) on the generated Python stubs.
add_test(NAME python_client_test
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py
    --server-bin $<TARGET_FILE:sigparam-server>
    --stubs ${SIGPARAM_PROTO_PYTHON_DIR}
    --data ${SIGPARAM_TEST_DATA_DIR})
set_tests_properties(python_client_test PROPERTIES LABELS client TIMEOUT 120)
