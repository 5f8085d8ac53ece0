# The glTF test assets: make_gltf_assets (the scene's plain and Draco forms, from two bundled
# models, and mushroom-high with a procedural COLOR_0) and tests/assets/make-assets.sh (then
# gltfpack's meshopt and quantized forms) write them into SIGPARAM_GLTF_ASSETS_DIR as the CTest
# fixture `gltf_assets`, which the tests that read them require. scripts/validate-gltf.sh makes
# them too (build/make_gltf_assets).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
add_executable(make_gltf_assets make_gltf_assets.cpp)
# draco's encoder, linked as sigparam_core links its decoder (SIGPARAM_LINK_DRACO, core/CMakeLists.txt).
target_link_libraries(make_gltf_assets PRIVATE sigparam_core ${SIGPARAM_LINK_DRACO} nlohmann_json::nlohmann_json)
target_include_directories(make_gltf_assets PRIVATE ${CMAKE_SOURCE_DIR}/tests)
add_test(NAME make_gltf_assets
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/make-assets.sh $<TARGET_FILE:make_gltf_assets>
    ${SIGPARAM_TEST_DATA_DIR} ${SIGPARAM_GLTF_ASSETS_DIR})
set_tests_properties(make_gltf_assets PROPERTIES FIXTURES_SETUP gltf_assets LABELS core TIMEOUT 120)
