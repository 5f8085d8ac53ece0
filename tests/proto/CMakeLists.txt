# test_wire: the wire library the server and the SDK share (proto/convert).
add_executable(test_wire wire_test.cpp)
target_link_libraries(test_wire PRIVATE sigparam_proto_convert GTest::gtest_main)
target_include_directories(test_wire PRIVATE ${CMAKE_SOURCE_DIR}/tests)
gtest_discover_tests(test_wire DISCOVERY_TIMEOUT 120 PROPERTIES LABELS proto)
