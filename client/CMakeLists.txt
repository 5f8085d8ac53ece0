# The C++ client SDK (libsigparam_client, CMake package `sigparam` -> sigparam::client) and the
# remote commands of the `sigparam` CLI.
find_package(gRPC CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# A shared library so its users need neither gRPC nor protobuf at build time (the public header has
# no gRPC types). It carries its own copy of core/src/util/status.cpp (Status is in its API).
add_library(sigparam_client SHARED sdk/src/client.cpp ${CMAKE_SOURCE_DIR}/core/src/util/status.cpp)
add_library(sigparam::client ALIAS sigparam_client)
set_target_properties(sigparam_client PROPERTIES
  EXPORT_NAME client VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(sigparam_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/sdk/include>
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/core/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(sigparam_client PRIVATE sigparam_proto_convert gRPC::grpc++ OpenSSL::Crypto)
target_compile_features(sigparam_client PUBLIC cxx_std_20)
target_compile_options(sigparam_client PRIVATE -Wall -Wextra -Wno-unused-parameter)

install(TARGETS sigparam_client EXPORT sigparamTargets COMPONENT sdk
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES sdk/include/sigparam/client/client.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/sigparam/client COMPONENT sdk)
# The header-only core types the SDK's API uses (Status, Result, Progress, BakeOptions/Inputs/Outputs).
install(FILES ${CMAKE_SOURCE_DIR}/core/include/sigparam/util/status.h
              ${CMAKE_SOURCE_DIR}/core/include/sigparam/util/progress.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/sigparam/util COMPONENT sdk)
install(FILES ${CMAKE_SOURCE_DIR}/core/include/sigparam/pipeline/bake_types.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/sigparam/pipeline COMPONENT sdk)
install(EXPORT sigparamTargets NAMESPACE sigparam:: COMPONENT sdk
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sigparam)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/sigparamConfig.cmake.in
  "@PACKAGE_INIT@\ninclude(\"\${CMAKE_CURRENT_LIST_DIR}/sigparamTargets.cmake\")\ncheck_required_components(sigparam)\n")
configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/sigparamConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/sigparamConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sigparam)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/sigparamConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/sigparamConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/sigparamConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sigparam COMPONENT sdk)

# Remote commands of the CLI.
target_sources(sigparam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli/remote/remote_commands.cpp)
target_link_libraries(sigparam PRIVATE sigparam_client)
target_compile_definitions(sigparam PRIVATE SIGPARAM_WITH_REMOTE=1)

if(SIGPARAM_BUILD_TESTS)
  add_subdirectory(${CMAKE_SOURCE_DIR}/tests/server ${CMAKE_BINARY_DIR}/tests/server)
  add_subdirectory(${CMAKE_SOURCE_DIR}/tests/client ${CMAKE_BINARY_DIR}/tests/client)
endif()
