add_library(biscale_core
  src/angular_domain.cpp
  src/atomic_file.cpp
  src/brdf.cpp
  src/brdf_error.cpp
  src/brdf_models.cpp
  src/brdf_slice.cpp
  src/dense_products.cpp
  src/designed_svbrdf.cpp
  src/geometry.cpp
  src/image_io.cpp
  src/json_util.cpp
  src/merl_brdf.cpp
  src/nnls.cpp
  src/pbr_import.cpp
  src/provenance.cpp
  src/rgl_brdf.cpp
  src/svbrdf.cpp
  src/tabulated_brdf.cpp
  src/vector_exp.cpp
)
if(MVEC_LIBRARY)
  target_sources(biscale_core PRIVATE src/vector_exp_avx2.cpp)
  set_source_files_properties(src/vector_exp_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  set_source_files_properties(src/vector_exp.cpp PROPERTIES COMPILE_DEFINITIONS BISCALE_HAVE_AVX2_EXP)
  target_link_libraries(biscale_core PRIVATE ${MVEC_LIBRARY})
endif()
target_include_directories(biscale_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(biscale_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE blis::blis OpenEXR::OpenEXR opencv_core opencv_imgproc opencv_imgcodecs TBB::tbb OpenSSL::Crypto)
target_compile_definitions(biscale_core PUBLIC BISCALE_VERSION="${PROJECT_VERSION}")
biscale_fuzz_feedback(src/brdf.cpp src/brdf_models.cpp src/image_io.cpp src/json_util.cpp src/merl_brdf.cpp src/rgl_brdf.cpp
  src/svbrdf.cpp src/tabulated_brdf.cpp)
