# test_client: the C++ SDK against real sigparam-server processes on loopback ports; the installed
# CMake package built into a separate consumer project; the Python client.
file(GLOB SIGPARAM_CLIENT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(SIGPARAM_CLIENT_TEST_SOURCES)
  add_executable(test_client ${SIGPARAM_CLIENT_TEST_SOURCES})
  target_link_libraries(test_client PRIVATE sigparam_client sigparam_core GTest::gtest_main
                        nlohmann_json::nlohmann_json)
  target_include_directories(test_client PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(test_client PRIVATE
    SIGPARAM_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
    SIGPARAM_SERVER_PATH="$<TARGET_FILE:sigparam-server>"
    SIGPARAM_CLI_PATH="$<TARGET_FILE:sigparam>"
    SIGPARAM_BUILD_DIR="${CMAKE_BINARY_DIR}"
    SIGPARAM_CONSUMER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/consumer"
    SIGPARAM_CMAKE_COMMAND="${CMAKE_COMMAND}")
  if(EXISTS ${CMAKE_SOURCE_DIR}/core/src/pipeline/bake.cpp)
    target_compile_definitions(test_client PRIVATE SIGPARAM_TEST_HAVE_BAKE=1)
  endif()
  add_dependencies(test_client sigparam-server sigparam)
  gtest_discover_tests(test_client DISCOVERY_TIMEOUT 120 PROPERTIES LABELS client TIMEOUT 180)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py)
  if(EXISTS ${CMAKE_SOURCE_DIR}/core/src/pipeline/bake.cpp)
    set(_have_bake 1)
  else()
    set(_have_bake 0)
  endif()
  add_test(NAME python_client_test
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py
      --server-bin $<TARGET_FILE:sigparam-server>
      --stubs ${SIGPARAM_PROTO_PYTHON_DIR}
      --data ${CMAKE_SOURCE_DIR}/tests/data
      --have-bake ${_have_bake})
  set_tests_properties(python_client_test PROPERTIES LABELS client TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()
