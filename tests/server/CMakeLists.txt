# test_server: starts real sigparam-server processes on loopback ports and talks to them through the
# generated gRPC stubs (not the SDK), so it can send malformed streams.
file(GLOB SIGPARAM_SERVER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(SIGPARAM_SERVER_TEST_SOURCES)
  add_executable(test_server ${SIGPARAM_SERVER_TEST_SOURCES})
  target_link_libraries(test_server PRIVATE sigparam_proto gRPC::grpc++ GTest::gtest_main)
  target_include_directories(test_server PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(test_server PRIVATE
    SIGPARAM_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
    SIGPARAM_SERVER_PATH="$<TARGET_FILE:sigparam-server>"
    SIGPARAM_CLI_PATH="$<TARGET_FILE:sigparam>")
  if(EXISTS ${CMAKE_SOURCE_DIR}/core/src/pipeline/bake.cpp)
    target_compile_definitions(test_server PRIVATE SIGPARAM_TEST_HAVE_BAKE=1)
  endif()
  if(EXISTS ${CMAKE_SOURCE_DIR}/core/src/mesh/mesh_io.cpp)
    target_compile_definitions(test_server PRIVATE SIGPARAM_TEST_HAVE_MESH_IO=1)
  endif()
  add_dependencies(test_server sigparam-server sigparam)
  gtest_discover_tests(test_server DISCOVERY_TIMEOUT 120 PROPERTIES LABELS server TIMEOUT 120)
endif()
