cmake_minimum_required(VERSION 3.25)
project(biscale VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BISCALE_NATIVE "Optimize for the building machine's CPU (-march=native)" OFF)
option(BISCALE_BUILD_TESTS "Build the GoogleTest suite" ON)

add_compile_options(-Wall -Wextra)
if(BISCALE_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenEXR 3 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)
find_package(TIFF REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(TBB REQUIRED)
find_package(Ceres 2 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
# FLANN's C++ API is header templates over liblz4; its pkg-config file drags
# in HDF5 and MPI, which biscale does not use.
find_path(FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)

add_subdirectory(core)
add_subdirectory(charts)
add_subdirectory(capture)
add_subdirectory(reconstruct)
add_subdirectory(gamut)
add_subdirectory(mapping)
add_subdirectory(cli)
add_subdirectory(bench)

if(BISCALE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
