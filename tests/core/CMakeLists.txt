# One test executable test_core_<area> per directory <area>/, at build/ (docs name build/test_core_bake).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
file(GLOB SIGPARAM_CORE_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${SIGPARAM_CORE_TEST_DIRS})
  if(IS_DIRECTORY ${dir})
    get_filename_component(area ${dir} NAME)
    file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cpp)
    add_executable(test_core_${area} ${srcs})
    target_link_libraries(test_core_${area} PRIVATE sigparam_core GTest::gtest_main nlohmann_json::nlohmann_json
                          TinyGLTF::TinyGLTF ${CMAKE_DL_LIBS})
    target_include_directories(test_core_${area} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
    target_compile_definitions(test_core_${area} PRIVATE SIGPARAM_TEST_DATA_DIR="${SIGPARAM_TEST_DATA_DIR}"
      SIGPARAM_GLTF_ASSETS_DIR="${SIGPARAM_GLTF_ASSETS_DIR}")
    set(fixtures "")
    if(area STREQUAL "mesh")  # reads the glTF assets (tests/assets); checks an internal decoder header
      set(fixtures gltf_assets)
      target_include_directories(test_core_${area} PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
    elseif(area STREQUAL "pipeline")  # bakes the glTF assets onto their own UVs
      set(fixtures gltf_assets)
    elseif(area STREQUAL "signal")  # checks the internal hierarchy of normal shooting
      target_include_directories(test_core_${area} PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
    endif()
    gtest_discover_tests(test_core_${area} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS core
      FIXTURES_REQUIRED "${fixtures}")
  endif()
endforeach()
