# A project outside gladius that uses the installed package, as a user's would.
cmake_minimum_required(VERSION 3.25)
project(gladius_consumer LANGUAGES CXX)
find_package(gladius REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE gladius::gladius)
