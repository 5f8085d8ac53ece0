# The tests mirror the code they test: core/<area>/, e2e/ (the CLI), proto/ (the wire library),
# server/, client/, deploy/; and the benchmarks (bench/) and fuzzers (fuzz/); assets/ makes the
# glTF assets some of them read.
set(SIGPARAM_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
# The glTF assets made from the bundled models (assets/), the CTest fixture gltf_assets.
set(SIGPARAM_GLTF_ASSETS_DIR ${CMAKE_BINARY_DIR}/gltf-assets)
if(SIGPARAM_BUILD_TESTS)
  add_subdirectory(assets)
  add_subdirectory(core)
  add_subdirectory(e2e)
  if(SIGPARAM_BUILD_SERVICE)
    add_subdirectory(proto)
    add_subdirectory(server)
    add_subdirectory(client)
    add_subdirectory(deploy)
  endif()
endif()
if(SIGPARAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SIGPARAM_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
