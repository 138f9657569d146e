add_library(biscale_mapping
  src/height_field.cpp
  src/visibility.cpp
  src/effective_brdf.cpp
  src/facet_weights.cpp
  src/height_step.cpp
  src/brdf_mapping.cpp
  src/shading_frame_mapping.cpp
  src/ink_assignment.cpp
  src/brdf_clusters.cpp
  src/shared_weights.cpp
  src/svbrdf_mapping.cpp
  src/patches_file.cpp
  src/run_manifest.cpp
  src/whole_surface.cpp
  src/print_files.cpp
  src/render.cpp
  src/printing_gamut.cpp
)
target_include_directories(biscale_mapping PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(biscale_mapping
  PUBLIC biscale_gamut biscale_charts biscale_core
  PRIVATE TBB::tbb Ceres::ceres opencv_core opencv_imgproc ZLIB::ZLIB lib3mf::lib3mf)
biscale_fuzz_feedback(src/patches_file.cpp src/whole_surface.cpp)
