add_library(biscale_capture
  src/rig.cpp
  src/hdr.cpp
  src/virtual_inks.cpp
  src/linear_light.cpp
  src/virtual_lab.cpp
  src/session.cpp
  src/camera_calibration.cpp
  src/light_stages.cpp
  src/open_devices.cpp
  src/v4l2_camera.cpp
  src/aravis_camera.cpp
)
target_include_directories(biscale_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(biscale_capture
  PUBLIC biscale_core biscale_charts
  PRIVATE opencv_core opencv_imgproc opencv_calib3d opencv_aruco TBB::tbb PkgConfig::V4L2 PkgConfig::ARAVIS)
biscale_fuzz_feedback(src/rig.cpp src/session.cpp)
