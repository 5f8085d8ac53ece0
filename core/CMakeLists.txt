# sigparam_status: Status and Result (util/status), compiled once, in one small (PIC) static library
# that sigparam_core, the wire library and the client SDK link.
add_library(sigparam_status STATIC src/util/status.cpp)
target_include_directories(sigparam_status PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_options(sigparam_status PRIVATE -Wall -Wextra -Wno-unused-parameter)

# sigparam_gltf_pack: a glTF's container and JSON, the rules for the files it names, and packGltf
# (mesh/gltf_pack.h), in one small (PIC) static library that sigparam_core and the client SDK link
# (the SDK packs a .gltf and its files into one GLB before an upload). No tinygltf, no Eigen.
set(SIGPARAM_GLTF_PACK_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/mesh/glb_container.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/mesh/gltf_document.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/mesh/gltf_json_checks.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/mesh/gltf_uri.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/mesh/gltf_pack.cpp)
add_library(sigparam_gltf_pack STATIC ${SIGPARAM_GLTF_PACK_SOURCES})
target_include_directories(sigparam_gltf_pack PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(sigparam_gltf_pack PUBLIC sigparam_status PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(sigparam_gltf_pack PRIVATE -Wall -Wextra -Wno-unused-parameter)

# sigparam_core: one library; its sources are all .cpp files under src/<area>/ (but util/status.cpp
# and the sources of sigparam_gltf_pack).
file(GLOB SIGPARAM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
list(REMOVE_ITEM SIGPARAM_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/util/status.cpp
  ${SIGPARAM_GLTF_PACK_SOURCES})
add_library(sigparam_core STATIC ${SIGPARAM_CORE_SOURCES})
target_include_directories(sigparam_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# Draco is linked statically, after tinygltf and stb: libdraco.so exports a copy of tinygltf and
# stb_image (its glTF transcoder's) that would take libtinygltf.so's place in the process, and
# libdraco.a holds them in one object. libtinygltf.so (core's references) and libstb.so (the stbi_
# functions libtinygltf.so needs; --no-as-needed, or the linker leaves them to the archive) come
# first on the link line, so that nothing is left for that object and only draco's decoder is
# taken from the archive. SIGPARAM_LINK_DRACO is that sequence, for any target that links draco;
# tests/core/mesh checks where tinygltf's code lives at run time.
find_library(SIGPARAM_STB_LIBRARY stb REQUIRED)
set(SIGPARAM_LINK_DRACO TinyGLTF::TinyGLTF -Wl,--push-state,--no-as-needed ${SIGPARAM_STB_LIBRARY}
    -Wl,--pop-state draco::draco_static CACHE INTERNAL "")
target_link_libraries(sigparam_core
  PUBLIC sigparam_status sigparam_gltf_pack Eigen3::Eigen Threads::Threads
  PRIVATE CGAL::CGAL nlohmann_json::nlohmann_json PNG::PNG ZLIB::ZLIB JPEG::JPEG ${SIGPARAM_LINK_DRACO}
          meshoptimizer::meshoptimizer)
target_compile_options(sigparam_core PRIVATE -Wall -Wextra -Wno-unused-parameter)
# CGAL emits a warning when compiled in Release without this; we always build with NDEBUG there.
target_compile_definitions(sigparam_core PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK=ON)
