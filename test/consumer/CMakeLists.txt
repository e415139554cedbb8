# Builds main.cpp against an installed multiact: cmake -DCMAKE_PREFIX_PATH=<prefix>.
cmake_minimum_required(VERSION 3.14)
project(multiact_consumer CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(multiact 0.1 REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE multiact::multiact)
