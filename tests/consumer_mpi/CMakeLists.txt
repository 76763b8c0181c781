# A C program that runs an installed sphark on MPI ranks through its C API (sphark/sphark_mpi.h).
cmake_minimum_required(VERSION 3.20)
project(sphark_consumer_mpi LANGUAGES C CXX)  # CXX: the static library's runtime is linked as C++
find_package(sphark 0.1 REQUIRED)
if(NOT SPHARK_HAVE_MPI)
  message(FATAL_ERROR "this sphark is built without MPI: no sphark/sphark_mpi.h")
endif()
find_package(MPI REQUIRED COMPONENTS C)
find_package(SUNDIALS REQUIRED COMPONENTS nvecserial nvecmpiplusx)
add_executable(consumer_mpi main.c)
target_link_libraries(consumer_mpi PRIVATE sphark::sphark MPI::MPI_C SUNDIALS::nvecserial SUNDIALS::nvecmpiplusx)
set_target_properties(consumer_mpi PROPERTIES LINKER_LANGUAGE CXX)
