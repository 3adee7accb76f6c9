cmake_minimum_required(VERSION 3.25)
project(subsoil_dem VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# No -ffast-math: the engine promises bitwise-reproducible results, which re-association would break.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
# -fno-math-errno: sqrt need not set errno, so it compiles to one instruction without a branch to libm; the
# results are the same bits (IEEE square root either way).
# -ffp-contract=off: never fuse a*b+c into one FMA, which rounds once instead of twice; with it the bits are the
# same whatever instruction set DEM_ARCH allows.
add_compile_options(-Wall -Wextra -fno-math-errno -ffp-contract=off)
# DEM_ARCH: the -march of the build, e.g. x86-64-v3 (AVX2, most CPUs since 2015) or native; empty keeps the
# compiler's portable default. Same results either way; x86-64-v3 was 6 % faster on the thesis-scale plough
# (docs/results/thesis_sweep/README.md).
set(DEM_ARCH "" CACHE STRING "CPU for -march (empty: the compiler's default)")
if(DEM_ARCH)
  add_compile_options(-march=${DEM_ARCH})
endif()

find_package(MPI REQUIRED COMPONENTS CXX)
find_package(fmt REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(Catch2 REQUIRED)
# HDF5 (Debian libhdf5-openmpi-dev): FindHDF5 try-compiles C, and must pick the openmpi flavour (h5pcc).
enable_language(C)
set(HDF5_PREFER_PARALLEL ON)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "found a serial HDF5 (${HDF5_INCLUDE_DIRS}); install libhdf5-openmpi-dev")
endif()

# Physics: never talks MPI.
file(GLOB_RECURSE DEM_CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp src/deck/*.cpp src/scenarios/*.cpp)
add_library(dem_core STATIC ${DEM_CORE_SOURCES})
# -fno-trapping-math lets GCC turn the selects of the blocked passes (ball pairs, wall contacts, the law of motion and
# the exact sums of its work) into vector blends: it assumes no program reads the floating-point exception flags, and
# none does. The results are the same bits.
set_source_files_properties(src/core/ball_contacts_block.cpp src/core/leapfrog.cpp src/core/fixed_sum.cpp
                            src/core/wall_contact_lanes.cpp
                            PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
target_include_directories(dem_core PUBLIC src)
target_link_libraries(dem_core PUBLIC fmt::fmt Eigen3::Eigen PkgConfig::TOMLPP)
target_compile_definitions(dem_core PUBLIC DEM_VERSION="${PROJECT_VERSION}")

# Parallel layer: the only code that includes mpi.h.
file(GLOB_RECURSE DEM_PARALLEL_SOURCES CONFIGURE_DEPENDS src/parallel/*.cpp)
if(DEM_PARALLEL_SOURCES)
  add_library(dem_parallel STATIC ${DEM_PARALLEL_SOURCES})
  target_link_libraries(dem_parallel PUBLIC dem_core MPI::MPI_CXX HDF5::HDF5)
  find_library(METIS_LIB metis REQUIRED)  # Debian libmetis-dev; header /usr/include/metis.h
  target_link_libraries(dem_parallel PUBLIC ${METIS_LIB})
else()
  add_library(dem_parallel INTERFACE)
  target_link_libraries(dem_parallel INTERFACE dem_core MPI::MPI_CXX HDF5::HDF5)
endif()

add_executable(dem src/app/main.cpp)
target_link_libraries(dem PRIVATE dem_parallel)
target_include_directories(dem PRIVATE /usr/include)  # CLI11 is header-only

# Benchmarks: built, never run by ctest.
file(GLOB DEM_BENCH_SOURCES CONFIGURE_DEPENDS bench/*.cpp)
foreach(src ${DEM_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dem_core)
endforeach()

# Tests: every tests/test_*.cpp is one Catch2 executable and one ctest entry.
enable_testing()
add_library(catch_main OBJECT tests/catch_main.cpp)
target_link_libraries(catch_main PUBLIC Catch2::Catch2)
file(GLOB DEM_TEST_SOURCES CONFIGURE_DEPENDS tests/test_*.cpp)
foreach(src ${DEM_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} $<TARGET_OBJECTS:catch_main>)
  target_link_libraries(${name} PRIVATE dem_core Catch2::Catch2)
  target_compile_definitions(${name} PRIVATE DEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" DEM_EXE="$<TARGET_FILE:dem>")
  add_dependencies(${name} dem)
  add_test(NAME ${name} COMMAND ${name})
endforeach()
# Command-line tests (tests/cli_*.cpp) drive `dem` through mpiexec on 1-4 ranks; they link the parallel layer
# for HDF5 read-back but are not themselves MPI programs.
file(GLOB DEM_CLI_TEST_SOURCES CONFIGURE_DEPENDS tests/cli_*.cpp)
foreach(src ${DEM_CLI_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} $<TARGET_OBJECTS:catch_main>)
  target_link_libraries(${name} PRIVATE dem_parallel Catch2::Catch2)
  target_compile_definitions(${name} PRIVATE DEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" DEM_EXE="$<TARGET_FILE:dem>"
                                             DEM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(${name} dem)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endforeach()
# MPI tests (tests/mpi_*.cpp) run under mpiexec -n 2.
file(GLOB DEM_MPI_TEST_SOURCES CONFIGURE_DEPENDS tests/mpi_*.cpp)
foreach(src ${DEM_MPI_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dem_parallel Catch2::Catch2)
  target_compile_definitions(${name} PRIVATE DEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" DEM_EXE="$<TARGET_FILE:dem>")
  add_test(NAME ${name} COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe ${MPIEXEC_PREFLAGS} $<TARGET_FILE:${name}> ${MPIEXEC_POSTFLAGS})
  # Open MPI refuses root without these; CI runs as root.
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endforeach()
find_program(DEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(DEM_PYTHON3)
  add_test(NAME py_calibration COMMAND ${DEM_PYTHON3} -m unittest discover -s ${CMAKE_SOURCE_DIR}/scripts/tests -v)
  # The small direct shear of the lab tests (issue 5) runs `dem` twice (about 30 s on one core).
  add_test(NAME py_lab_shear COMMAND ${DEM_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/tests/lab_shear_ci.py)
  set_tests_properties(py_lab_shear PROPERTIES ENVIRONMENT "DEM_EXE=$<TARGET_FILE:dem>")
  # A shear test from a shared prepared sample is the single deck's test, bit for bit (three small runs, ~15 s).
  add_test(NAME py_lab_shared_sample COMMAND ${DEM_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/tests/lab_shared_sample_ci.py)
  set_tests_properties(py_lab_shared_sample PROPERTIES ENVIRONMENT "DEM_EXE=$<TARGET_FILE:dem>")
endif()
