# libFuzzer harnesses of every file reader a user can be handed (BISCALE_FUZZ).
# Each runs as a ctest test labelled `fuzz` for BISCALE_FUZZ_SECONDS on its
# seed corpus: small valid files (tests/fuzz/seeds, README there; samples/),
# or a valid folder whose files the inputs replace one at a time (folder
# formats).
# scripts/fuzz.sh runs them for longer and prints a table.
set(BISCALE_FUZZ_SECONDS 30 CACHE STRING "seconds each fuzz harness runs under ctest")

set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/seeds)
set(samples ${PROJECT_SOURCE_DIR}/samples)

# One harness binary for every reader (fuzz_reader.cpp; run_fuzzer.sh names the
# reader). biscale_fuzzer(NAME SEEDS file-or-folder...) adds the test of a file
# format's reader; biscale_fuzzer(NAME FOLDER dir) that of a folder format's.
add_executable(fuzz_readers fuzz_reader.cpp)
target_link_libraries(fuzz_readers PRIVATE biscale_mapping biscale_capture biscale_charts biscale_gamut)
target_compile_options(fuzz_readers PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_readers PRIVATE -fsanitize=fuzzer)

function(biscale_fuzzer name)
  cmake_parse_arguments(ARG "" "FOLDER" "SEEDS" ${ARGN})
  if(ARG_FOLDER)
    set(seed_args --folder ${ARG_FOLDER})
  else()
    set(seed_args ${ARG_SEEDS})
  endif()
  add_test(NAME fuzz.${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh $<TARGET_FILE:fuzz_readers> ${BISCALE_FUZZ_SECONDS}
                   ${CMAKE_BINARY_DIR}/fuzz/${name} ${name} ${seed_args})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()

biscale_fuzzer(rgl SEEDS ${seeds}/rgl)
biscale_fuzzer(merl SEEDS ${seeds}/merl)
biscale_fuzzer(tabulated SEEDS ${seeds}/tabulated)
biscale_fuzzer(brdf_spec SEEDS ${seeds}/brdf_spec)
biscale_fuzzer(exr SEEDS ${seeds}/exr ${seeds}/tabulated)
biscale_fuzzer(picture SEEDS ${seeds}/picture)
biscale_fuzzer(ink_tiff SEEDS ${seeds}/ink_tiff)
biscale_fuzzer(svbrdf FOLDER ${seeds}/svbrdf)
biscale_fuzzer(gamut SEEDS ${seeds}/gamut)
biscale_fuzzer(measurements SEEDS ${seeds}/measurements)
biscale_fuzzer(chart SEEDS ${seeds}/chart)
biscale_fuzzer(rig SEEDS ${samples}/rig)
biscale_fuzzer(session FOLDER ${seeds}/session)
biscale_fuzzer(patches SEEDS ${seeds}/patches)
biscale_fuzzer(surface FOLDER ${seeds}/surface)
