add_library(biscale_charts
  src/ink_set.cpp
  src/ink_image.cpp
  src/ink_chart.cpp
  src/chart_detection.cpp
  src/vernier.cpp
)
target_include_directories(biscale_charts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(biscale_charts
  PUBLIC biscale_core
  PRIVATE TIFF::TIFF opencv_core opencv_imgproc opencv_calib3d opencv_aruco)
biscale_fuzz_feedback(src/ink_chart.cpp src/ink_image.cpp)
