# The `sigparam` CLI and, with SIGPARAM_BUILD_SERVICE, the C++ client SDK (libsigparam_client,
# CMake package `sigparam` -> sigparam::client) that the CLI's remote commands use.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# ---------------------------------------------------------------------------- SDK
if(SIGPARAM_BUILD_SERVICE)
  # A shared library so its users need neither gRPC nor protobuf at build time (the public header
  # has no gRPC types). Status is in its API: it holds the whole of sigparam_status.
  add_library(sigparam_client SHARED sdk/src/client.cpp)
  add_library(sigparam::client ALIAS sigparam_client)
  set_target_properties(sigparam_client PROPERTIES
    EXPORT_NAME client VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
  target_include_directories(sigparam_client PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/sdk/include>
    $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/core/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(sigparam_client PRIVATE sigparam_proto_convert sigparam_gltf_pack gRPC::grpc++)  # (and sigparam_status)
  set_target_properties(sigparam_client PROPERTIES LINK_LIBRARY_OVERRIDE_sigparam_status WHOLE_ARCHIVE)
  target_compile_features(sigparam_client PUBLIC cxx_std_20)
  target_compile_options(sigparam_client PRIVATE -Wall -Wextra -Wno-unused-parameter)

  install(TARGETS sigparam_client EXPORT sigparamTargets COMPONENT sdk
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(FILES sdk/include/sigparam/client/client.h
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/sigparam/client COMPONENT sdk)
  # The core headers the SDK's API uses, all header-only but status.h, whose functions the SDK
  # ships (Status, Result, Progress, BakeOptions/Inputs/Outputs).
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
endif()

# ---------------------------------------------------------------------------- CLI
# Local analyze, bake and eval; with SIGPARAM_BUILD_SERVICE also `bake --server`, `jobs` and
# `health` through the SDK (cli/remote/). At build/sigparam, where the scripts and docs name it.
file(GLOB SIGPARAM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(sigparam ${SIGPARAM_CLI_SOURCES})
set_target_properties(sigparam PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(sigparam PRIVATE sigparam_core CLI11::CLI11 nlohmann_json::nlohmann_json)
if(SIGPARAM_BUILD_SERVICE)
  target_sources(sigparam PRIVATE cli/remote/remote_commands.cpp)
  target_link_libraries(sigparam PRIVATE sigparam_client)
  target_compile_definitions(sigparam PRIVATE SIGPARAM_WITH_REMOTE=1)
endif()
