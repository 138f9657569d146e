add_library(biscale_gamut
  src/basis_fit.cpp
  src/ink_interpolation.cpp
  src/ink_lookup.cpp
  src/gamut.cpp
  src/gamut_plot.cpp
)
target_include_directories(biscale_gamut PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(biscale_gamut SYSTEM PRIVATE ${FLANN_INCLUDE_DIR})
target_link_libraries(biscale_gamut
  PUBLIC biscale_core
  PRIVATE Ceres::ceres TBB::tbb PkgConfig::LZ4 ZLIB::ZLIB opencv_core opencv_imgproc)
biscale_fuzz_feedback(src/gamut.cpp)
