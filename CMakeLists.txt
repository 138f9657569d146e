cmake_minimum_required(VERSION 3.25)
project(biscale VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# A lab builds biscale on the machine that maps its prints, and mapping's
# inner loops (Gram products, Beckmann lobes over many pairs) are several
# times faster with the CPU's own vector width; packagers of portable
# binaries turn this off.
# Off by default: with -march=native Eigen's AVX reductions sum in an order
# that depends on each vector's address modulo 64, since Debian's static Ceres
# pins Eigen's allocations to 16-byte alignment; results then differ in their
# last bits between runs, which the mapping's alternation amplifies.
option(BISCALE_NATIVE "Optimize for the building machine's CPU (-march=native: faster, not bit-reproducible)" OFF)
option(BISCALE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(BISCALE_BUILD_BENCH "Build the benchmarks (bench/)" ON)
# The second test configuration (scripts/sanitize.sh): every target built
# with AddressSanitizer and UndefinedBehaviorSanitizer, any report fatal.
option(BISCALE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# libFuzzer harnesses of every file reader (tests/fuzz); needs clang.
option(BISCALE_FUZZ "Build the libFuzzer harnesses of the file readers (clang)" OFF)

add_compile_options(-Wall -Wextra)
if(BISCALE_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native BISCALE_HAS_MARCH_NATIVE)
  if(NOT BISCALE_HAS_MARCH_NATIVE)
    message(FATAL_ERROR "the compiler does not take -march=native; configure with -DBISCALE_NATIVE=OFF")
  endif()
  add_compile_options(-march=native)
  # Eigen's documented guard for code built with other SIMD flags than a
  # library it links with (Debian's static Ceres): both then agree on the
  # alignment of Eigen's allocations, and our code keeps the wide kernels.
  add_compile_definitions(EIGEN_MAX_ALIGN_BYTES=16)
  # GCC 12 reports its own AVX-512 intrinsics, as Eigen inlines them, as
  # reading an uninitialized '__Y' and partial masked loads as out of bounds
  # (a GCC 12 false positive, gone in GCC 13): hundreds of false warnings per build.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    add_compile_options(-Wno-maybe-uninitialized -Wno-array-bounds)
  endif()
endif()

if(BISCALE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(BISCALE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "BISCALE_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
endif()
# biscale_fuzz_feedback(SOURCES...), called by each module for its file
# readers' sources: with BISCALE_FUZZ they give the fuzzer its coverage
# feedback. The compute code a reader hands its data to is left out: tracing
# every comparison of the mapping's inner loops would slow the unit tests of
# this build, which link the same libraries, far beyond the sanitizers' cost.
function(biscale_fuzz_feedback)
  if(BISCALE_FUZZ)
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
  endif()
endfunction()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenEXR 3 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)
find_package(TIFF REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(TBB REQUIRED)
find_package(Ceres 2 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenSSL 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(V4L2 REQUIRED IMPORTED_TARGET libv4l2)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
# lib3mf's pkg-config file asks for libzip's static library, which Debian's
# lib3mf-dev does not pull in; its shared library brings what it needs.
find_path(LIB3MF_INCLUDE_DIR Model/COM/NMR_DLLInterfaces.h PATH_SUFFIXES lib3mf REQUIRED)
find_library(LIB3MF_LIBRARY 3MF REQUIRED)
add_library(lib3mf::lib3mf UNKNOWN IMPORTED)
set_target_properties(lib3mf::lib3mf PROPERTIES IMPORTED_LOCATION "${LIB3MF_LIBRARY}"
                                                INTERFACE_INCLUDE_DIRECTORIES "${LIB3MF_INCLUDE_DIR}")
# FLANN's C++ API is header templates over liblz4; its pkg-config file drags
# in HDF5 and MPI, which biscale does not use.
find_path(FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)
# BLIS for the normal equations' dense products (core/dense_products.hpp).
# Whichever build of it the system's alternatives select (serial, OpenMP,
# pthreads), each call asks it for one thread: TBB owns the cores, and a
# threaded product's sums would depend on its thread count.
find_path(BLIS_INCLUDE_DIR blis.h PATH_SUFFIXES blis-serial REQUIRED)
find_library(BLIS_LIBRARY NAMES blis REQUIRED)
add_library(blis::blis UNKNOWN IMPORTED)
set_target_properties(blis::blis PROPERTIES IMPORTED_LOCATION "${BLIS_LIBRARY}"
                                            INTERFACE_INCLUDE_DIRECTORIES "${BLIS_INCLUDE_DIR}")
# glibc's vector math library (libmvec, part of libc6-dev on x86-64) for the
# AVX2 exp of core/vector_exp.hpp; elsewhere std::exp serves alone.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  find_library(MVEC_LIBRARY mvec)
endif()

add_subdirectory(core)
add_subdirectory(charts)
add_subdirectory(capture)
add_subdirectory(reconstruct)
add_subdirectory(gamut)
add_subdirectory(mapping)
add_subdirectory(cli)
if(BISCALE_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(BISCALE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(BISCALE_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
