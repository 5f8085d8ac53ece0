# test_e2e: the `sigparam` CLI run as a process on the bundled samples and the glTF assets made from
# them (tests/assets).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
file(GLOB SIGPARAM_E2E_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(test_e2e ${SIGPARAM_E2E_TESTS})
target_link_libraries(test_e2e PRIVATE sigparam_core GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(test_e2e PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(test_e2e PRIVATE
  SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}"
  SIGPARAM_GLTF_ASSETS_DIR="${SIGPARAM_GLTF_ASSETS_DIR}"
  SIGPARAM_CLI_PATH="$<TARGET_FILE:sigparam>")
add_dependencies(test_e2e sigparam)
gtest_discover_tests(test_e2e DISCOVERY_TIMEOUT 120 PROPERTIES LABELS e2e FIXTURES_REQUIRED gltf_assets)
