# A separate project that uses the installed SDK: find_package(sigparam CONFIG) -> sigparam::client.
cmake_minimum_required(VERSION 3.22)
project(sigparam_consumer LANGUAGES CXX)
find_package(sigparam CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE sigparam::client)
