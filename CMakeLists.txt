cmake_minimum_required(VERSION 3.20)
project(matpoint VERSION 0.1.0 DESCRIPTION "Material Point Method simulator" LANGUAGES C CXX)

option(MATPOINT_BUILD_TESTS "Build the Catch2 test suite" ON)
option(MATPOINT_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
# On by default: matpoint is built where it runs (scripts/run, scripts/test), and the transfers'
# four-lane packs gain most from AVX and FMA (2D float benchmark: 16.5 M particle-steps/s portable,
# 22 M native). OFF gives a binary for any x86-64.
option(MATPOINT_NATIVE "Tune for the build machine (-march=native)" ON)
option(MATPOINT_FUZZ "Build the libFuzzer targets in fuzz/ (clang; implies the sanitizers)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Debian 12 packages only (see scripts/install-deps); nothing is downloaded.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CGAL REQUIRED)
find_package(assimp REQUIRED)
find_package(PNG REQUIRED)
# MPI (Debian: libopenmpi-dev): distributed runs under mpirun, on by default where it is found.
find_package(MPI COMPONENTS C QUIET)
option(MATPOINT_MPI "Build the distributed (mpirun) step with MPI" ${MPI_C_FOUND})
if(MATPOINT_MPI AND NOT MPI_C_FOUND)
  message(FATAL_ERROR "MATPOINT_MPI=ON, but no MPI was found (Debian: apt-get install libopenmpi-dev openmpi-bin)")
endif()
message(STATUS "matpoint: distributed runs (MPI): ${MATPOINT_MPI}")
# Debian's libopenvdb-dev ships its find module (and those of its dependencies) in cmake/OpenVDB.
find_path(MATPOINT_OPENVDB_MODULES FindOpenVDB.cmake
          PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE} /usr/lib /usr/local/lib PATH_SUFFIXES cmake/OpenVDB)
if(MATPOINT_OPENVDB_MODULES)
  list(APPEND CMAKE_MODULE_PATH ${MATPOINT_OPENVDB_MODULES})
endif()
find_package(OpenVDB REQUIRED)
# The Python module (Debian: pybind11-dev, python3-dev), for Debian's own python3 (where
# python3-numpy and python3-h5py install), not another python3 first on PATH.
if(NOT DEFINED PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
endif()
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the tests and scripts run")
endif()
find_package(pybind11 CONFIG QUIET)
option(MATPOINT_PYTHON "Build the Python module into build/python/ (pybind11)" ${pybind11_FOUND})
if(MATPOINT_PYTHON AND NOT pybind11_FOUND)
  message(FATAL_ERROR "MATPOINT_PYTHON=ON, but pybind11 was not found (Debian: apt-get install pybind11-dev python3-dev)")
endif()
message(STATUS "matpoint: Python module: ${MATPOINT_PYTHON}")
if(MATPOINT_PYTHON)
  # The libraries link into the module as well as the executables. -fno-semantic-interposition:
  # position-independent code that GCC may still inline across the core's functions as before
  # (its default with -fPIC assumes any exported function can be replaced at load time).
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

# ---- warnings and build flavour as INTERFACE targets -------------------------------------------
add_library(matpoint_warnings INTERFACE)
add_library(matpoint::warnings ALIAS matpoint_warnings)
target_compile_options(matpoint_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter>
  # core/pack4.h's 32-byte double packs: GCC notes that passing them by value would change the
  # ABI with AVX on; they only pass between inline functions of one build.
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wno-psabi>)
if(MATPOINT_NATIVE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12's own avx512fintrin.h trips -Wmaybe-uninitialized on its "undefined" placeholder
  # operands wherever Eigen uses AVX-512 (GCC bug 105593, fixed in GCC 13).
  target_compile_options(matpoint_warnings INTERFACE -Wno-maybe-uninitialized)
endif()

add_library(matpoint_flags INTERFACE)
add_library(matpoint::flags ALIAS matpoint_flags)
if(MATPOINT_SANITIZE)
  # Undefined behaviour stops the program (as a test failure), it is not just printed. Left out:
  # UBSan's null, alignment and vptr checks, which more than double the compile time of the
  # Eigen-heavy files (simulation_double_3.cpp: 93 s with them, 41 s without) and add little here:
  # a null or misaligned dereference still stops the run through AddressSanitizer's SEGV report,
  # and matpoint has no polymorphic type that a wrong cast could reach.
  set(MATPOINT_SANITIZERS -fsanitize=address,undefined -fno-sanitize=null,alignment,vptr -fno-sanitize-recover=undefined)
  target_compile_options(matpoint_flags INTERFACE ${MATPOINT_SANITIZERS} -fno-omit-frame-pointer)
  # Eigen's aligned allocation is its own under AddressSanitizer (__SANITIZE_ADDRESS__), the C
  # library's otherwise: one choice for every file, instrumented or not (the uninstrumented
  # instances below), or memory one allocates the other frees wrongly.
  target_compile_definitions(matpoint_flags INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=0)
  target_link_options(matpoint_flags INTERFACE ${MATPOINT_SANITIZERS})
endif()
if(MATPOINT_NATIVE)
  target_compile_options(matpoint_flags INTERFACE -march=native)
endif()
if(MATPOINT_PYTHON AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(matpoint_flags INTERFACE -fno-semantic-interposition)
endif()
if(MATPOINT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MATPOINT_FUZZ needs clang (libFuzzer): configure with CXX=clang++ CC=clang")
  endif()
  # The libraries get coverage instrumentation; each fuzz target links libFuzzer's main.
  target_compile_options(matpoint_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                                                  -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(matpoint_flags INTERFACE -fsanitize=address,undefined)
endif()

# ---- geometry: shapes, meshes and sampling (CGAL, assimp) -----------------------------------------
add_library(matpoint_geometry STATIC
  src/matpoint/geometry/mesh.cpp
  src/matpoint/geometry/mesh_generators.cpp
  src/matpoint/geometry/sampling.cpp
  src/matpoint/geometry/shapes.cpp)
add_library(matpoint::geometry ALIAS matpoint_geometry)
target_include_directories(matpoint_geometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(matpoint_geometry
  PUBLIC Eigen3::Eigen TBB::tbb matpoint::flags
  PRIVATE CGAL::CGAL assimp::assimp matpoint::warnings)

# ---- core: the simulation (Eigen, TBB, nlohmann_json; colliders use geometry) ---------------------
# The one place where the core is instantiated: one generated translation unit per scalar type and
# dimension (src/matpoint/step/simulation_impl.h holds the definitions), compiled in parallel.
set(MATPOINT_INSTANCES "double,2" "double,3" "float,2" "float,3")
set(MATPOINT_INSTANCE_SOURCES)
foreach(instance ${MATPOINT_INSTANCES})
  string(REPLACE "," "_" suffix "${instance}")
  set(file "${CMAKE_CURRENT_BINARY_DIR}/generated/simulation_${suffix}.cpp")
  file(CONFIGURE OUTPUT "${file}" CONTENT
    "#include \"matpoint/step/simulation_impl.h\"\ntemplate class matpoint::Simulation<${instance}>;\n")
  list(APPEND MATPOINT_INSTANCE_SOURCES "${file}")
  # The sanitizer suite runs the 2D cases (tests/CMakeLists.txt), mostly in double: there only the
  # 2D double instance is instrumented, the others are built to link (instrumented, 3D double and 2D
  # float took 278 and 276 s to compile, now 62 and 54). The portable float paths still
  # run in its float cases, and the test files' own instances of the lane code are instrumented.
  if(MATPOINT_SANITIZE AND NOT suffix STREQUAL "double_2")
    set_source_files_properties("${file}" PROPERTIES COMPILE_OPTIONS "-fno-sanitize=all")
  endif()
endforeach()
add_library(matpoint_core STATIC
  src/matpoint/core/json_reader.cpp
  src/matpoint/colliders/collider.cpp
  src/matpoint/distributed/communicator.cpp
  ${MATPOINT_INSTANCE_SOURCES})
add_library(matpoint::core ALIAS matpoint_core)
target_include_directories(matpoint_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(matpoint_core
  PUBLIC Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json matpoint::geometry matpoint::flags
  PRIVATE matpoint::warnings)
# Only communicator.cpp includes mpi.h: the rest of the core compiles the same with or without MPI.
if(MATPOINT_MPI)
  target_compile_definitions(matpoint_core PRIVATE MATPOINT_MPI)
  target_link_libraries(matpoint_core PRIVATE MPI::MPI_C)
endif()

# ---- io: HDF5 particle cache, XDMF sidecar, stats ------------------------------------------------
add_library(matpoint_io STATIC
  src/matpoint/io/cache_scene.cpp
  src/matpoint/io/checkpoint.cpp
  src/matpoint/io/particle_cache.cpp
  src/matpoint/io/stats_writer.cpp)
add_library(matpoint::io ALIAS matpoint_io)
target_include_directories(matpoint_io PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(matpoint_io
  PUBLIC matpoint::core ${HDF5_C_LIBRARIES}
  PRIVATE matpoint::warnings)

# ---- output: pictures (software renderer, libpng) and exports (PLY, VTK, OpenVDB, OBJ) -----------
add_library(matpoint_render STATIC
  src/matpoint/render/png_io.cpp
  src/matpoint/render/splat_renderer.cpp)
add_library(matpoint::render ALIAS matpoint_render)
target_link_libraries(matpoint_render
  PUBLIC matpoint::io
  PRIVATE PNG::PNG matpoint::warnings)

add_library(matpoint_export STATIC
  src/matpoint/export/point_exports.cpp
  src/matpoint/export/surface_export.cpp)
add_library(matpoint::export ALIAS matpoint_export)
target_link_libraries(matpoint_export
  PUBLIC matpoint::io
  PRIVATE OpenVDB::openvdb matpoint::warnings)

# ---- scene: JSON scenes and materials -> Simulation ---------------------------------------------
add_library(matpoint_scene STATIC
  src/matpoint/scene/scene_build.cpp
  src/matpoint/scene/scene_loader.cpp)
add_library(matpoint::scene ALIAS matpoint_scene)
target_compile_definitions(matpoint_scene PRIVATE
  MATPOINT_MATERIAL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/materials")
target_link_libraries(matpoint_scene
  PUBLIC matpoint::core
  PRIVATE matpoint::warnings)

# ---- the command line ----------------------------------------------------------------------------
add_library(matpoint_app STATIC
  src/app/advise.cpp
  src/app/command_line.cpp
  src/app/output_commands.cpp
  src/app/run_command.cpp
  src/app/scene_commands.cpp)
target_link_libraries(matpoint_app
  PUBLIC matpoint::scene matpoint::io matpoint::render matpoint::export
  PRIVATE matpoint::warnings)
target_compile_definitions(matpoint_app PRIVATE
  MATPOINT_VERIFICATION_RESULTS="${CMAKE_CURRENT_SOURCE_DIR}/docs/verification/results.csv")
add_executable(matpoint src/app/main.cpp)
target_link_libraries(matpoint PRIVATE matpoint_app matpoint::warnings)

# The Python module `matpoint` (src/python): build/python/matpoint.cpython-*.so, imported with
# PYTHONPATH=build/python.
if(MATPOINT_PYTHON)
  # NO_EXTRAS: no link-time optimisation of the one binding file (16 s of a serial LTO link for
  # nothing: the core it calls is in the static libraries); symbols hidden as pybind11 advises.
  pybind11_add_module(matpoint_python MODULE NO_EXTRAS src/python/matpoint_module.cpp)
  set_target_properties(matpoint_python PROPERTIES OUTPUT_NAME matpoint LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python
                                                   CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(matpoint_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(matpoint_python PRIVATE matpoint_app matpoint::warnings)
endif()

# The verification studies' driver (scripts/verify runs it and draws the report).
add_executable(matpoint_verify verify/matpoint_verify.cpp)
target_link_libraries(matpoint_verify PRIVATE matpoint::scene matpoint::warnings)
target_compile_definitions(matpoint_verify PRIVATE MATPOINT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Memory bandwidth (bench/stream.cpp) for the roofline ratio of the benchmark figures.
add_executable(matpoint_stream bench/stream.cpp)
target_link_libraries(matpoint_stream PRIVATE TBB::tbb matpoint::warnings)

# Unity builds where the files of a target share most of their headers (the Eigen, TBB, JSON and
# matpoint headers: 5-7 s of each compile here): the io and app libraries (one unit each: 26 -> 17 s
# and 55 -> 36 s of compile) and the tests (tests/CMakeLists.txt). Left apart: the core's instance
# files (a minute of optimisation each, compiled in parallel), geometry and export, whose CGAL and
# OpenVDB files dominate and grew when merged (54 -> 59 s, 37 -> 41 s).
set_target_properties(matpoint_io matpoint_app PROPERTIES UNITY_BUILD ON)

if(MATPOINT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# libFuzzer targets (scripts/fuzz configures build-fuzz with them).
if(MATPOINT_FUZZ)
  add_subdirectory(fuzz)
endif()
