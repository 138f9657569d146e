include(GoogleTest)

add_executable(core_tests
  core/test_geometry.cpp
  core/test_microfacet.cpp
  core/test_brdf_models.cpp
  core/test_tabulated_brdf.cpp
  core/test_brdf_error.cpp
  core/test_nnls.cpp
  core/test_measured_brdf.cpp
  core/test_svbrdf.cpp
  core/test_pbr_import.cpp
)
target_link_libraries(core_tests PRIVATE biscale_core GTest::gtest_main opencv_core opencv_imgcodecs)
target_compile_definitions(core_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60)

add_executable(charts_tests charts/test_charts.cpp)
target_link_libraries(charts_tests PRIVATE biscale_charts GTest::gtest_main opencv_core opencv_imgproc)
target_compile_definitions(charts_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
gtest_discover_tests(charts_tests DISCOVERY_TIMEOUT 60)

add_executable(capture_tests capture/test_linear_light.cpp capture/test_hdr.cpp capture/test_session.cpp
  capture/test_rig_and_inks.cpp capture/test_camera_calibration.cpp
  capture/test_light_stages.cpp capture/test_v4l2_camera.cpp
  capture/test_aravis_camera.cpp)
target_link_libraries(capture_tests PRIVATE biscale_capture GTest::gtest_main TBB::tbb opencv_core opencv_calib3d opencv_aruco)
target_compile_definitions(capture_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples"
  BISCALE_CLI="$<TARGET_FILE:biscale>")
add_dependencies(capture_tests biscale)
gtest_discover_tests(capture_tests DISCOVERY_TIMEOUT 60)

add_executable(reconstruct_tests reconstruct/test_registration.cpp reconstruct/test_tile_fit.cpp
  reconstruct/test_reconstruct.cpp)
target_link_libraries(reconstruct_tests PRIVATE biscale_reconstruct GTest::gtest_main TBB::tbb)
target_compile_definitions(reconstruct_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
gtest_discover_tests(reconstruct_tests DISCOVERY_TIMEOUT 60)

add_test(NAME cli.commands
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.sh $<TARGET_FILE:biscale> ${PROJECT_SOURCE_DIR}/samples)

add_executable(gamut_tests gamut/test_basis_fit.cpp gamut/test_gamut.cpp)
target_link_libraries(gamut_tests PRIVATE biscale_gamut biscale_capture GTest::gtest_main TBB::tbb)
target_compile_definitions(gamut_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
gtest_discover_tests(gamut_tests DISCOVERY_TIMEOUT 60)

add_executable(mapping_tests mapping/test_effective_brdf.cpp mapping/test_height_step.cpp mapping/test_brdf_mapping.cpp
  mapping/test_shared_weights.cpp mapping/test_svbrdf_mapping.cpp)
target_link_libraries(mapping_tests PRIVATE biscale_mapping biscale_capture GTest::gtest_main TBB::tbb Ceres::ceres)
# The height step's gradient test reaches the mapping module's private header.
target_include_directories(mapping_tests PRIVATE ${PROJECT_SOURCE_DIR}/mapping/src)
target_compile_definitions(mapping_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
# The mapping tests hold the suite's longest (Fig. 9, about 9 minutes): a
# high cost makes a parallel ctest start them first, beside the others.
gtest_discover_tests(mapping_tests DISCOVERY_TIMEOUT 60 PROPERTIES COST 1000)

add_test(NAME capture.gige_loopback
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/capture/gige_loopback.sh $<TARGET_FILE:biscale> ${PROJECT_SOURCE_DIR}/samples)
set_tests_properties(capture.gige_loopback PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
