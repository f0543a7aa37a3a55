# flow_solver/: the C++ finite-element Darcy model (the default fluid participant).
# Debian's libhypre-dev ships no pkg-config file, so look for it directly when
# cmake/Dependencies.cmake did not find PkgConfig::HYPRE.
if(TARGET PkgConfig::HYPRE)
  set(flow_hypre PkgConfig::HYPRE)
else()
  find_library(HYPRE_LIBRARY HYPRE REQUIRED)
  find_path(HYPRE_INCLUDE_DIR HYPRE.h PATH_SUFFIXES hypre REQUIRED)
  set(flow_hypre ${HYPRE_LIBRARY})
  set(HYPRE_INCLUDE_DIRS ${HYPRE_INCLUDE_DIR})
endif()

#   sandcosim_flow              the FEM core: meshes, Darcy models, solvers, output; the
#                               protocol's plain types and the case reader, no transport
#   sandcosim_flow_participant  the two fluid participants over the participant API (ZeroMQ)
set(flow_participant_sources ${CMAKE_CURRENT_SOURCE_DIR}/src/flow_participant.cpp
                             ${CMAKE_CURRENT_SOURCE_DIR}/src/darcy_transient_participant.cpp)
file(GLOB flow_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM flow_sources ${flow_participant_sources})
add_library(sandcosim_flow STATIC ${flow_sources})
add_library(sandcosim::flow ALIAS sandcosim_flow)
target_include_directories(sandcosim_flow PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(sandcosim_flow SYSTEM PRIVATE ${GMSH_INCLUDE_DIR} ${CHOLMOD_INCLUDE_DIR}
                           ${HYPRE_INCLUDE_DIRS})
# GCC 12 with -march=native reports -Wmaybe-uninitialized inside Eigen's AVX-512 reductions
# (avx512fintrin.h, a false positive); PUBLIC so every user of these headers builds under
# the dev preset's -Werror.
target_compile_options(sandcosim_flow PUBLIC
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<CXX_COMPILER_ID:GNU>>:-Wno-maybe-uninitialized>)
target_link_libraries(sandcosim_flow PUBLIC sandcosim_protocol sandcosim_case Eigen3::Eigen
  PRIVATE sandcosim_flags sandcosim_hdf5 ${flow_hypre} MPI::MPI_CXX ${GMSH_LIBRARY}
          ${CHOLMOD_LIBRARY})

add_library(sandcosim_flow_participant STATIC ${flow_participant_sources})
target_link_libraries(sandcosim_flow_participant PUBLIC sandcosim_flow sandcosim_transport
                      PRIVATE sandcosim_flags sandcosim_hdf5)

add_executable(flow_solver app/flow_main.cpp)
target_link_libraries(flow_solver PRIVATE sandcosim_flow_participant sandcosim_hdf5 sandcosim_flags)
include(${CMAKE_CURRENT_SOURCE_DIR}/fenicsx/fenicsx.cmake OPTIONAL)
