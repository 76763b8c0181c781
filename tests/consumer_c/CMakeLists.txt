# A C program that uses an installed sphark through its C API (sphark/sphark.h).
cmake_minimum_required(VERSION 3.20)
project(sphark_consumer_c LANGUAGES C CXX)  # CXX: the static library's runtime is linked as C++
find_package(sphark 0.1 REQUIRED)
add_executable(consumer_c main.c)
target_link_libraries(consumer_c PRIVATE sphark::sphark)
set_target_properties(consumer_c PROPERTIES LINKER_LANGUAGE CXX)
