# dem_solver/: the 2-D discrete element model of sand grains.
#   sandcosim_dem              the model (and the porosity map onto a coupling mesh): the
#                              protocol's plain types and the case reader, no transport
#   sandcosim_dem_participant  the coupled window loop over the participant API (ZeroMQ)
set(dem_exchange ${CMAKE_CURRENT_SOURCE_DIR}/src/coupling/window_exchange.cpp)
file(GLOB dem_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
list(REMOVE_ITEM dem_sources ${dem_exchange})
add_library(sandcosim_dem STATIC ${dem_sources})
add_library(sandcosim::dem ALIAS sandcosim_dem)
target_include_directories(sandcosim_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(sandcosim_dem PUBLIC sandcosim_protocol sandcosim_case OpenMP::OpenMP_CXX
                      sandcosim_hdf5 PRIVATE sandcosim_flags)
# -O3 for the force and integration loops (Release's default is -O2 in some generators).
target_compile_options(sandcosim_dem PRIVATE $<$<CONFIG:Release>:-O3>)

add_library(sandcosim_dem_participant STATIC ${dem_exchange})
target_include_directories(sandcosim_dem_participant PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(sandcosim_dem_participant PUBLIC sandcosim_dem sandcosim_transport
                      PRIVATE sandcosim_flags)

add_executable(dem_solver app/dem_main.cpp)
target_link_libraries(dem_solver PRIVATE sandcosim_dem_participant sandcosim_flags)
add_subdirectory(lammps)
# The disc kernel's arithmetic as written, so its two pair passes (one scalar, one with the
# law vectorised) give the same bits: no multiply-add fused at the compiler's choice (GCC fuses
# wherever it can by default, and where it can depends on the code around) and no straight-line
# vectorising of one contact's arithmetic (GCC 12 turns its rotations into fused complex
# multiply-adds even without contraction). std::sqrt vectorises only when it need not set
# errno (its argument is a sum of squares).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/force_kernel.cpp
                            PROPERTIES COMPILE_OPTIONS
                            "-ffp-contract=off;-fno-tree-slp-vectorize;-fno-math-errno")
