add_library(biscale_reconstruct
  src/registration.cpp
  src/tile_samples.cpp
  src/tile_fit.cpp
  src/reconstruct.cpp
)
target_include_directories(biscale_reconstruct PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(biscale_reconstruct
  PUBLIC biscale_capture biscale_charts biscale_core
  PRIVATE opencv_core opencv_calib3d Ceres::ceres TBB::tbb)
