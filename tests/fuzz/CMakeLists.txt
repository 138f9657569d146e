# libFuzzer harnesses of every file reader a user can be handed (BISCALE_FUZZ).
# Each runs as a ctest test labelled `fuzz` for BISCALE_FUZZ_SECONDS on its
# seed corpus: small valid files (tests/fuzz/seeds, README there; samples/),
# or a valid folder whose files the inputs replace one at a time (folder
# formats).
# scripts/fuzz.sh runs them for longer and prints a table.
set(BISCALE_FUZZ_SECONDS 30 CACHE STRING "seconds each fuzz harness runs under ctest")

set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/seeds)
set(samples ${PROJECT_SOURCE_DIR}/samples)

# biscale_fuzzer(NAME EXTENSION .ext SEEDS file-or-folder...) for a file format;
# biscale_fuzzer(NAME FOLDER dir) for a folder format.
function(biscale_fuzzer name)
  cmake_parse_arguments(ARG "" "EXTENSION;FOLDER" "SEEDS" ${ARGN})
  add_executable(fuzz_${name} fuzz_reader.cpp)
  target_link_libraries(fuzz_${name} PRIVATE biscale_mapping biscale_capture biscale_charts biscale_gamut)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${name} PRIVATE BISCALE_FUZZ_READER="${name}"
                             BISCALE_FUZZ_EXTENSION="${ARG_EXTENSION}" BISCALE_FUZZ_FOLDER="${ARG_FOLDER}")
  if(ARG_FOLDER)
    set(seed_args --folder ${ARG_FOLDER})
  else()
    set(seed_args ${ARG_SEEDS})
  endif()
  add_test(NAME fuzz.${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh $<TARGET_FILE:fuzz_${name}> ${BISCALE_FUZZ_SECONDS}
                   ${CMAKE_BINARY_DIR}/fuzz/${name} ${seed_args})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()

biscale_fuzzer(rgl EXTENSION .bsdf SEEDS ${seeds}/rgl)
biscale_fuzzer(merl EXTENSION .binary SEEDS ${seeds}/merl)
biscale_fuzzer(tabulated EXTENSION .exr SEEDS ${seeds}/tabulated)
biscale_fuzzer(brdf_spec EXTENSION .json SEEDS ${seeds}/brdf_spec)
biscale_fuzzer(exr EXTENSION .exr SEEDS ${seeds}/exr ${seeds}/tabulated)
biscale_fuzzer(picture EXTENSION .png SEEDS ${seeds}/picture)
biscale_fuzzer(ink_tiff EXTENSION .tif SEEDS ${seeds}/ink_tiff)
biscale_fuzzer(svbrdf FOLDER ${seeds}/svbrdf)
biscale_fuzzer(gamut EXTENSION .gamut SEEDS ${seeds}/gamut)
biscale_fuzzer(measurements EXTENSION .json SEEDS ${seeds}/measurements)
biscale_fuzzer(chart EXTENSION .json SEEDS ${seeds}/chart)
biscale_fuzzer(rig EXTENSION .json SEEDS ${samples}/rig)
biscale_fuzzer(session FOLDER ${seeds}/session)
biscale_fuzzer(patches EXTENSION .bin SEEDS ${seeds}/patches)
biscale_fuzzer(surface FOLDER ${seeds}/surface)
