# A solver that uses an installed sphark: configure with -DCMAKE_PREFIX_PATH=<sphark prefix>.
cmake_minimum_required(VERSION 3.20)
project(sphark_consumer LANGUAGES CXX)
find_package(sphark 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE sphark::sphark)  # SUNDIALS (arkode) comes with it
