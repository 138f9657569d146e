include(GoogleTest)

# Every test carries a label: `unit` (fast; `ctest -L unit`), `accuracy` (the
# long protocols that check a target against ground truth) or `cli` (the
# program end to end). biscale_gtests(TARGET [ACCURACY test ...] [HEAVY test ...])
# discovers a test program's tests, the ACCURACY ones (gtest names) labelled
# and costed apart so that a parallel ctest starts them first. HEAVY tests,
# unit tests of seconds each, are labelled `heavy` instead of `unit`: the
# Release configuration runs them, the sanitizer configuration
# (scripts/sanitize.sh, many times slower) and `ctest -L unit` leave them out.
function(biscale_gtests target)
  cmake_parse_arguments(ARG "" "" "ACCURACY;HEAVY" ${ARGN})
  list(JOIN ARG_ACCURACY ":" accuracy)
  list(JOIN ARG_HEAVY ":" heavy)
  set(apart ${ARG_ACCURACY} ${ARG_HEAVY})
  list(JOIN apart ":" apart)
  if(apart)
    gtest_discover_tests(${target} TEST_FILTER "-${apart}" DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
  else()
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
  endif()
  if(heavy)
    gtest_discover_tests(${target} TEST_FILTER "${heavy}" DISCOVERY_TIMEOUT 60 PROPERTIES LABELS heavy)
  endif()
  if(accuracy)
    gtest_discover_tests(${target} TEST_FILTER "${accuracy}" DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS accuracy COST 1000)
  endif()
endfunction()

add_executable(core_tests
  core/test_atomic_file.cpp
  core/test_geometry.cpp
  core/test_microfacet.cpp
  core/test_brdf_models.cpp
  core/test_tabulated_brdf.cpp
  core/test_brdf_error.cpp
  core/test_nnls.cpp
  core/test_dense_products.cpp
  core/test_vector_exp.cpp
  core/test_rgl_brdf.cpp
  core/test_merl_brdf.cpp
  core/test_svbrdf.cpp
  core/test_pbr_import.cpp
  core/test_image_io.cpp
  core/test_check.cpp
  core/test_designed_svbrdf.cpp
)
target_link_libraries(core_tests PRIVATE biscale_core GTest::gtest_main opencv_core opencv_imgcodecs TBB::tbb)
target_compile_definitions(core_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
biscale_gtests(core_tests HEAVY Microfacet.SmithG1ConservesProjectedArea Microfacet.BeckmannIsNormalized
  Microfacet.GgxIsNormalized)

add_executable(charts_tests charts/test_ink_chart.cpp charts/test_chart_detection.cpp charts/test_ink_image.cpp
  charts/test_vernier.cpp)
target_link_libraries(charts_tests PRIVATE biscale_charts GTest::gtest_main opencv_core opencv_imgproc)
target_compile_definitions(charts_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
biscale_gtests(charts_tests)

add_executable(capture_tests capture/test_linear_light.cpp capture/test_hdr.cpp capture/test_session.cpp
  capture/test_rig.cpp capture/test_virtual_inks.cpp capture/test_camera_calibration.cpp
  capture/test_light_stages.cpp capture/test_open_devices.cpp capture/test_v4l2_camera.cpp
  capture/test_aravis_camera.cpp)
target_link_libraries(capture_tests PRIVATE biscale_capture GTest::gtest_main TBB::tbb opencv_core opencv_calib3d opencv_aruco)
target_compile_definitions(capture_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples"
  BISCALE_CLI="$<TARGET_FILE:biscale>")
add_dependencies(capture_tests biscale)
biscale_gtests(capture_tests ACCURACY CameraCalibration.* HEAVY SignalTest.KilledOrInterruptedSessionsResumeToTheSameFrames
  AravisCamera.ReportsABadIdAndATimeout)

add_executable(reconstruct_tests reconstruct/test_registration.cpp reconstruct/test_tile_fit.cpp
  reconstruct/test_reconstruct.cpp)
target_link_libraries(reconstruct_tests PRIVATE biscale_reconstruct GTest::gtest_main TBB::tbb)
target_compile_definitions(reconstruct_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
biscale_gtests(reconstruct_tests ACCURACY WholeChart.PerPixelFitsMakeParameterMaps
  WholeChart.RecoversEveryInkCombinationsBrdf HEAVY WholeChart.RefusesIncompleteSessionsAndOtherCharts TileFit.FindsTheF0TilesShare
  Registration.RecoversTheHiddenChartPlacement)

add_test(NAME cli.commands
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.sh $<TARGET_FILE:biscale> ${PROJECT_SOURCE_DIR}/samples
                 ${CMAKE_BINARY_DIR}/artifacts)
set_tests_properties(cli.commands PROPERTIES LABELS cli COST 500)

add_executable(gamut_tests gamut/test_basis_fit.cpp gamut/test_gamut.cpp gamut/test_gamut_plot.cpp
  gamut/test_ink_interpolation.cpp gamut/test_ink_lookup.cpp)
target_link_libraries(gamut_tests PRIVATE biscale_gamut biscale_capture biscale_reconstruct GTest::gtest_main TBB::tbb
  ZLIB::ZLIB)
target_compile_definitions(gamut_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
biscale_gtests(gamut_tests ACCURACY Gamut.VirtualInkSetBasisInterpolationAndLookup
  Gamut.VirtualInkSetBasisSizeFromTheData BasisFit.RecoversCombinationsOfAKnownBasis
  HEAVY Gamut.RefusesDamagedFilesAndBadInput Gamut.AFitWithoutAclsStartsIsWrittenAndReadBack
  Gamut.ABasisSizeCurveIsWrittenAndReadBack)

add_executable(mapping_tests mapping/test_height_field.cpp mapping/test_visibility.cpp
  mapping/test_facet_weights.cpp mapping/test_effective_brdf.cpp mapping/test_height_step.cpp mapping/test_brdf_mapping.cpp
  mapping/test_shared_weights.cpp mapping/test_brdf_clusters.cpp mapping/test_ink_assignment.cpp mapping/test_svbrdf_mapping.cpp mapping/test_shading_frame_mapping.cpp mapping/test_whole_surface.cpp mapping/test_run_manifest.cpp mapping/test_print_files.cpp
  mapping/test_render.cpp mapping/test_printing_gamut.cpp)
target_link_libraries(mapping_tests PRIVATE biscale_mapping biscale_capture GTest::gtest_main TBB::tbb Ceres::ceres lib3mf::lib3mf)
# The height step's gradient test reaches the mapping module's private header.
target_include_directories(mapping_tests PRIVATE ${PROJECT_SOURCE_DIR}/mapping/src)
target_compile_definitions(mapping_tests PRIVATE BISCALE_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
# Kill-and-resume protocols within a stage's work: what they check (a resume
# repeats the run) does not depend on the basis, and the 12-term run below,
# whose weights solves on the tests' small grids take ten times longer,
# leaves them out.
set(mapping_kills SvbrdfMapping.AKilledTurnedRepresentativeResumesAfterItsLastFinishedAlternation
  SvbrdfMapping.AKillDuringABlocksHeightRoundsLosesOnlyTheRoundsSinceTheLastSave
  WholeSurface.AKillWithinABlockOrAClassLosesOnlyTheWorkSinceTheLastSave)
set(mapping_accuracy BrdfMapping.KnownBiscaleMaterialsAreMappedBack BrdfMapping.BundledMeasuredBrdfs
  BrdfMapping.AnInksOwnBrdfIsPrintedAsWellAsMapped EffectiveBrdf.MatchesAnIndependentMonteCarloRayTracer)
biscale_gtests(mapping_tests ACCURACY ${mapping_accuracy}
  HEAVY WholeSurface.SameResultOnAnyThreadsAndAfterAResume WholeSurface.SweepsMoveOnlyTheSharedBoundariesAndLowerTheError
  SvbrdfMapping.ShadingFramesMapTheTurnedPixelsAndKeepTheRest SvbrdfMapping.ShadingFrameRepresentativesStartFromTheirNeighbour
  SharedWeightDesign.PaperGridMemberRefit SvbrdfMapping.SameResultOnAnyThreadsAndAfterAResume
  HeightStep.AnalyticGradientMatchesDifferences BrdfClusters.MembersStartFromTheirRepresentative
  PrintingGamut.AreasCountTheTargetsBelowTheBoundOnAnyThreads PrintingGamut.TargetsInTheBaseCoatsColourAreWithinTheInksReach
  BrdfMapping.SameResultWithAnyThreadCount
  Render.TheSameOnAnyThreadsAndBadOptionsAreRefused BrdfMapping.InitializationFindsAPyramidsSlopes
  ${mapping_kills})
# The mapping tests again on a 12-term gamut (no code path may assume the
# paper's N_m = 6): all but the accuracy protocols, whose figures are the
# bundled 6-term gamut's, and the kill protocols above; in the Release
# configuration only (label heavy).
list(JOIN mapping_accuracy ":" mapping_accuracy_filter)
list(JOIN mapping_kills ":" mapping_kills_filter)
gtest_discover_tests(mapping_tests TEST_FILTER "-${mapping_accuracy_filter}:${mapping_kills_filter}" TEST_PREFIX "terms12." DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS heavy ENVIRONMENT "BISCALE_TEST_GAMUT=${PROJECT_SOURCE_DIR}/samples/gamut/virtual_inks_12.gamut")

add_test(NAME capture.gige_loopback
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/capture/gige_loopback.sh $<TARGET_FILE:biscale> ${PROJECT_SOURCE_DIR}/samples)
set_tests_properties(capture.gige_loopback PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS cli)
