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
  SIGPARAM_CLI_PATH="$<TARGET_FILE:sigparam>"
  SIGPARAM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_e2e sigparam)
gtest_discover_tests(test_e2e DISCOVERY_TIMEOUT 120 PROPERTIES LABELS e2e FIXTURES_REQUIRED gltf_assets)

# The result rendered by three.js in headless chromium (scripts/render-normals.js): the tangent-space
# normal map must lower the view-space normal error against the source to at most 0.9 of the bare
# mesh's, and be within 5 % of the object-space map of the same atlas rendered as three.js's
# ObjectSpaceNormalMap; the same render with the map's green channel flipped (the other bitangent convention) must
# exceed that bound (--flip-y passes only then), so the check can fail.
set(SIGPARAM_RENDER_DIR ${CMAKE_BINARY_DIR}/render-test)
set(SIGPARAM_RENDER_BAKE "'$<TARGET_FILE:sigparam>' bake '${SIGPARAM_TEST_DATA_DIR}/mushroom-low.glb' --signal '${SIGPARAM_TEST_DATA_DIR}/mushroom-high.glb' --size 512 -q")
add_test(NAME render_normal_map COMMAND sh -c
  "rm -rf '${SIGPARAM_RENDER_DIR}' && ${SIGPARAM_RENDER_BAKE} -o '${SIGPARAM_RENDER_DIR}' && ${SIGPARAM_RENDER_BAKE} --normal-space object -o '${SIGPARAM_RENDER_DIR}/object' && node '${CMAKE_SOURCE_DIR}/scripts/render-normals.js' '${SIGPARAM_RENDER_DIR}/result.glb' '${SIGPARAM_TEST_DATA_DIR}/mushroom-high.glb' '${SIGPARAM_RENDER_DIR}/object/texture.png'")
set_tests_properties(render_normal_map PROPERTIES LABELS e2e FIXTURES_SETUP render_result TIMEOUT 300)
add_test(NAME render_normal_map_flipped_green_fails COMMAND node ${CMAKE_SOURCE_DIR}/scripts/render-normals.js --flip-y
  ${SIGPARAM_RENDER_DIR}/result.glb ${SIGPARAM_TEST_DATA_DIR}/mushroom-high.glb)
set_tests_properties(render_normal_map_flipped_green_fails PROPERTIES LABELS e2e
  FIXTURES_REQUIRED render_result TIMEOUT 300)

# The base colour of a colour bake rendered unlit by three.js (scripts/render-colors.js): mushroom-low
# baked at 512 with the COLOR_0 of the coloured mushroom-high of the glTF assets
# (tests/assets/make_gltf_assets.cpp); its baseColorTexture, read as sRGB as glTF defines it, must
# render within 0.02 RMS (sRGB units) of the source's vertex colours and at most 0.5 of the error of
# the bare mesh in the source's mean colour; the same texture read as linear data must fail that
# (--linear passes only then), so the check can fail.
set(SIGPARAM_RENDER_COLOR_DIR ${CMAKE_BINARY_DIR}/render-color-test)
set(SIGPARAM_COLOR_SOURCE ${SIGPARAM_GLTF_ASSETS_DIR}/mushroom-high-color.glb)
add_test(NAME render_base_color COMMAND sh -c
  "rm -rf '${SIGPARAM_RENDER_COLOR_DIR}' && '$<TARGET_FILE:sigparam>' bake '${SIGPARAM_TEST_DATA_DIR}/mushroom-low.glb' --signal '${SIGPARAM_COLOR_SOURCE}' --signal-kind color --size 512 -q -o '${SIGPARAM_RENDER_COLOR_DIR}' && node '${CMAKE_SOURCE_DIR}/scripts/render-colors.js' '${SIGPARAM_RENDER_COLOR_DIR}/result.glb' '${SIGPARAM_COLOR_SOURCE}'")
set_tests_properties(render_base_color PROPERTIES LABELS e2e FIXTURES_REQUIRED gltf_assets
  FIXTURES_SETUP render_color_result TIMEOUT 300)
add_test(NAME render_base_color_linear_read_fails COMMAND node ${CMAKE_SOURCE_DIR}/scripts/render-colors.js --linear
  ${SIGPARAM_RENDER_COLOR_DIR}/result.glb ${SIGPARAM_COLOR_SOURCE})
set_tests_properties(render_base_color_linear_read_fails PROPERTIES LABELS e2e
  FIXTURES_REQUIRED "gltf_assets;render_color_result" TIMEOUT 300)

# One atlas per material rendered by three.js: the two-material scene of the glTF assets baked at 512
# with its own base-colour texture as the signal (--atlas-per material), each part drawn with its
# own material's baseColorTexture against the scene drawn with its original texture and UVs, within
# the same bounds; without mipmaps (--no-mipmaps), since the scene's parts cover few pixels and the
# mip chains of differently laid-out textures differ more than their texels (scripts/render-colors.js).
set(SIGPARAM_RENDER_MATERIAL_DIR ${CMAKE_BINARY_DIR}/render-per-material-test)
add_test(NAME render_atlas_per_material COMMAND sh -c
  "rm -rf '${SIGPARAM_RENDER_MATERIAL_DIR}' && '$<TARGET_FILE:sigparam>' bake '${SIGPARAM_GLTF_ASSETS_DIR}/scene.gltf' --signal-kind basecolor --atlas-per material --size 512 -q -o '${SIGPARAM_RENDER_MATERIAL_DIR}' && node '${CMAKE_SOURCE_DIR}/scripts/render-colors.js' --no-mipmaps '${SIGPARAM_RENDER_MATERIAL_DIR}/result.glb' '${SIGPARAM_GLTF_ASSETS_DIR}/scene.glb'")
set_tests_properties(render_atlas_per_material PROPERTIES LABELS e2e FIXTURES_REQUIRED gltf_assets TIMEOUT 300)

# A bake through a real sigparam-server renders as the local one (tests/e2e/render-remote.sh: a server
# on a free loopback port, mushroom at 512 remote and local, scripts/render-normals.js --same: every
# pixel of the six views the same, the server stopped with SIGTERM and exiting 0); against the
# local bake at 256 the remote one must render differently (--expect-difference passes only then),
# so the comparison can fail.
if(SIGPARAM_BUILD_SERVICE)
  set(SIGPARAM_RENDER_REMOTE_DIR ${CMAKE_BINARY_DIR}/render-remote-test)
  add_test(NAME render_remote_same_as_local COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/render-remote.sh
    $<TARGET_FILE:sigparam> $<TARGET_FILE:sigparam-server> ${SIGPARAM_TEST_DATA_DIR}/mushroom-low.glb
    ${SIGPARAM_TEST_DATA_DIR}/mushroom-high.glb ${SIGPARAM_RENDER_REMOTE_DIR})
  set_tests_properties(render_remote_same_as_local PROPERTIES LABELS e2e
    FIXTURES_SETUP render_remote_result TIMEOUT 600)
  add_test(NAME render_remote_differs_from_other_size COMMAND sh -c
    "rm -rf '${SIGPARAM_RENDER_REMOTE_DIR}/local-256' && '$<TARGET_FILE:sigparam>' bake '${SIGPARAM_TEST_DATA_DIR}/mushroom-low.glb' --signal '${SIGPARAM_TEST_DATA_DIR}/mushroom-high.glb' --size 256 -q -o '${SIGPARAM_RENDER_REMOTE_DIR}/local-256' && node '${CMAKE_SOURCE_DIR}/scripts/render-normals.js' --same --expect-difference '${SIGPARAM_RENDER_REMOTE_DIR}/remote/result.glb' '${SIGPARAM_RENDER_REMOTE_DIR}/local-256/result.glb'")
  set_tests_properties(render_remote_differs_from_other_size PROPERTIES LABELS e2e
    FIXTURES_REQUIRED render_remote_result TIMEOUT 300)
endif()
