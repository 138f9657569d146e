add_library(biscale_mapping
  src/height_field.cpp
  src/visibility.cpp
  src/effective_brdf.cpp
  src/facet_weights.cpp
)
target_include_directories(biscale_mapping PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(biscale_mapping
  PUBLIC biscale_gamut biscale_core
  PRIVATE TBB::tbb)
