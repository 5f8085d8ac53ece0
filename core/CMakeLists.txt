# sigparam_status: Status and Result (util/status), compiled once, in one small (PIC) static library
# that sigparam_core, the wire library and the client SDK link.
add_library(sigparam_status STATIC src/util/status.cpp)
target_include_directories(sigparam_status PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_options(sigparam_status PRIVATE -Wall -Wextra -Wno-unused-parameter)

# sigparam_core: one library; its sources are all .cpp files under src/<area>/ (but util/status.cpp).
file(GLOB SIGPARAM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
list(REMOVE_ITEM SIGPARAM_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/util/status.cpp)
add_library(sigparam_core STATIC ${SIGPARAM_CORE_SOURCES})
target_include_directories(sigparam_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(sigparam_core
  PUBLIC sigparam_status Eigen3::Eigen Threads::Threads
  PRIVATE CGAL::CGAL TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json PNG::PNG)
target_compile_options(sigparam_core PRIVATE -Wall -Wextra -Wno-unused-parameter)
# CGAL emits a warning when compiled in Release without this; we always build with NDEBUG there.
target_compile_definitions(sigparam_core PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK=ON)
