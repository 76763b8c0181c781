# Install and export (issue 7): `cmake --install BUILD --prefix P` puts
#   P/include/sphark/...            the public headers (C++ and the C API sphark.h; built with
#                                   MPI also sphark_mpi.h)
#   P/lib/libsphark.a (or .so)      the library
#   P/bin/sphark                    the command
#   P/lib/cmake/sphark/             spharkConfig.cmake, spharkConfigVersion.cmake, spharkTargets.cmake
# so that another project says
#   find_package(sphark 0.1 REQUIRED)
#   target_link_libraries(my_solver PRIVATE sphark::sphark)
# The config finds the dependencies of the public headers (SUNDIALS arkode/cvode/nvecserial,
# Eigen3, OpenMP; built with MPI also MPI C/CXX and SUNDIALS nvecmpiplusx) and, for a static
# library, also the ones linked PRIVATE (HDF5 C, toml++), whose libraries a static archive's
# users must link.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(SPHARK_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/sphark CACHE STRING
    "Where spharkConfig.cmake is installed, relative to the prefix")

set_target_properties(sphark PROPERTIES EXPORT_NAME sphark)
install(TARGETS sphark EXPORT spharkTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS sphark_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The cases (the benches' defaults, and examples): PREFIX/share/sphark/cases.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/cases/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sphark/cases
        FILES_MATCHING PATTERN "*.toml")
if(SPHARK_HAVE_MPI)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/sphark DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp" PATTERN "*.h")
else()  # sphark_mpi.h (the C API on MPI ranks) only where it is built
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/sphark DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp" PATTERN "*.h" PATTERN "sphark_mpi.h" EXCLUDE)
endif()
install(EXPORT spharkTargets NAMESPACE sphark:: FILE spharkTargets.cmake
        DESTINATION ${SPHARK_INSTALL_CMAKEDIR})

get_target_property(_sphark_type sphark TYPE)
if(_sphark_type STREQUAL "STATIC_LIBRARY")
  set(SPHARK_STATIC_LIBRARY ON)
else()
  set(SPHARK_STATIC_LIBRARY OFF)
endif()
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/spharkConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/spharkConfig.cmake
                              INSTALL_DESTINATION ${SPHARK_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/spharkConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/spharkConfig.cmake ${PROJECT_BINARY_DIR}/spharkConfigVersion.cmake
        DESTINATION ${SPHARK_INSTALL_CMAKEDIR})
