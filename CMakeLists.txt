cmake_minimum_required(VERSION 3.25)
project(gaitsynth VERSION 0.1.0 LANGUAGES CXX)

# One library target per layer, each depending only on the layers below it:
#   engine (Eigen, NLopt)  <-  engine_io (JSON documents)  <-  sim (MuJoCo)  <-  render  <-  server  <-  gaitsynth (CLI)
# Sources are globbed per layer directory so each layer is "its folder".

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# GCC 12's -Wrestrict misfires inside std::char_traits<char>::copy when std::string concatenation is
# inlined at -O2 (GCC bug 105651, fixed in GCC 13); it says nothing about our code
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()
option(GAITSYNTH_WERROR "treat warnings as errors (CI)" OFF)
if(GAITSYNTH_WERROR)
  add_compile_options(-Werror)
endif()
option(GAITSYNTH_TESTS "build the tests and benchmarks (GoogleTest, Google Benchmark)" ON)
option(GAITSYNTH_RENDER "build the render layer" ON)
option(GAITSYNTH_SERVER "build the server layer" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
if(GAITSYNTH_TESTS)
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
endif()
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)

# --- engine: pure computation -------------------------------------------------------------------
file(GLOB ENGINE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/engine/*.cpp)
add_library(gaitsynth_engine STATIC ${ENGINE_SOURCES})
target_include_directories(gaitsynth_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gaitsynth_engine PUBLIC Eigen3::Eigen NLopt::nlopt Threads::Threads)

# --- engine_io: the JSON documents, shared by the CLI and the server --------------------
file(GLOB ENGINE_IO_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/engine/io/*.cpp)
add_library(gaitsynth_engine_io STATIC ${ENGINE_IO_SOURCES})
target_link_libraries(gaitsynth_engine_io PUBLIC gaitsynth_engine nlohmann_json::nlohmann_json)
# URDF import/export (engine/io/urdf.cpp): urdfdom parses, its TinyXML reads <transmission>
find_package(urdfdom REQUIRED)
target_link_libraries(gaitsynth_engine_io PRIVATE urdfdom::urdfdom_model)

# --- sim: closed-loop simulation in MuJoCo (robot as MJCF, gait tracking, robustness) -------------
file(GLOB SIM_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/sim/*.cpp)
# Debian's mujocoConfig.cmake names a missing qhull include directory: find the library directly.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
add_library(gaitsynth_sim STATIC ${SIM_SOURCES})
target_include_directories(gaitsynth_sim PUBLIC ${MUJOCO_INCLUDE_DIR})
target_link_libraries(gaitsynth_sim PUBLIC gaitsynth_engine_io ${MUJOCO_LIBRARY})

# --- render: off-screen drawing and image encoding ---------------------------------------------
file(GLOB RENDER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/render/*.cpp)
if(RENDER_SOURCES AND GAITSYNTH_RENDER)
  pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
  pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
  pkg_check_modules(FREETYPE REQUIRED IMPORTED_TARGET freetype2)
  find_package(PNG REQUIRED)
  find_package(GIF REQUIRED)
  find_package(fmt REQUIRED)
  add_library(gaitsynth_render STATIC ${RENDER_SOURCES})
  # OSMesa and EGL are opened at run time (render/shared_library.hpp): headers only here
  target_include_directories(gaitsynth_render PUBLIC ${PROJECT_SOURCE_DIR}
    PRIVATE ${OSMESA_INCLUDE_DIRS} ${EGL_INCLUDE_DIRS})
  # the renderer sees documents only: JSON, never the engine (docs/architecture.md §1)
  target_link_libraries(gaitsynth_render PUBLIC nlohmann_json::nlohmann_json
    PRIVATE PkgConfig::FREETYPE PNG::PNG GIF::GIF fmt::fmt ${CMAKE_DL_LIBS})
endif()

# --- server: HTTP, jobs, storage -----------------------------------------------------------------
file(GLOB SERVER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/server/*.cpp)
if(SERVER_SOURCES AND GAITSYNTH_SERVER)
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  pkg_check_modules(SQLITE REQUIRED IMPORTED_TARGET sqlite3)
  pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
  add_library(gaitsynth_server STATIC ${SERVER_SOURCES})
  target_link_libraries(gaitsynth_server PUBLIC gaitsynth_engine_io PkgConfig::HTTPLIB PkgConfig::SQLITE
    spdlog::spdlog PkgConfig::PQXX)
  if(TARGET gaitsynth_render)
    target_link_libraries(gaitsynth_server PUBLIC gaitsynth_render)
    target_compile_definitions(gaitsynth_server PUBLIC GAITSYNTH_HAS_RENDER=1)
  endif()
  target_compile_definitions(gaitsynth_server PUBLIC
    GAITSYNTH_WEB_DIR="${PROJECT_SOURCE_DIR}/web")
  # simulation jobs, MJCF and virtual constraints (server/simulation_*.cpp): sim sits below server
  target_link_libraries(gaitsynth_server PUBLIC gaitsynth_sim)
endif()

# --- the binaries ------------------------------------------------------------------------------------
# gaitsynth-service carries every command. gaitsynth, the one users run, carries the engine's,
# the study's and render's commands and hands serve, worker, simulate and export to
# gaitsynth-service (app/service_forward.cpp): it does not load libpq, cpp-httplib with OpenSSL or
# MuJoCo, two thirds of a process's start (docs/architecture.md §1).
file(GLOB APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/app/*.cpp)
if(NOT TARGET gaitsynth_render)
  list(FILTER APP_SOURCES EXCLUDE REGEX "render_command\\.cpp$")
endif()
if(NOT TARGET gaitsynth_server)
  list(FILTER APP_SOURCES EXCLUDE REGEX "serve_command\\.cpp$")
  list(FILTER APP_SOURCES EXCLUDE REGEX "worker_command\\.cpp$")
endif()
set(SERVICE_SOURCES ${APP_SOURCES})
list(FILTER SERVICE_SOURCES EXCLUDE REGEX "service_forward\\.cpp$")
add_executable(gaitsynth-service ${SERVICE_SOURCES})
target_link_libraries(gaitsynth-service PRIVATE gaitsynth_engine_io gaitsynth_sim CLI11::CLI11)
foreach(layer render server)
  if(TARGET gaitsynth_${layer})
    target_link_libraries(gaitsynth-service PRIVATE gaitsynth_${layer})
    string(TOUPPER ${layer} LAYER)
    target_compile_definitions(gaitsynth-service PRIVATE GAITSYNTH_HAS_${LAYER}=1)
  endif()
endforeach()

set(SMALL_SOURCES ${APP_SOURCES})
list(FILTER SMALL_SOURCES EXCLUDE REGEX "(serve|worker|simulate)_command\\.cpp$")
add_executable(gaitsynth ${SMALL_SOURCES})
target_link_libraries(gaitsynth PRIVATE gaitsynth_engine_io CLI11::CLI11)
target_compile_definitions(gaitsynth PRIVATE GAITSYNTH_SERVICE_FORWARD=1)
if(TARGET gaitsynth_render)
  target_link_libraries(gaitsynth PRIVATE gaitsynth_render)
  target_compile_definitions(gaitsynth PRIVATE GAITSYNTH_HAS_RENDER=1)
endif()
# only the shared libraries its own code calls
target_link_options(gaitsynth PRIVATE -Wl,--as-needed)
add_dependencies(gaitsynth gaitsynth-service)

if(NOT GAITSYNTH_TESTS)
  return()
endif()

# --- tests: one GoogleTest executable per layer, mirroring the source tree -------------------------
enable_testing()
include(GoogleTest)
foreach(area engine io sim render server)
  file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/${area}/*.cpp)
  if(TEST_SOURCES)
    add_executable(test_${area} ${TEST_SOURCES})
    target_link_libraries(test_${area} PRIVATE gaitsynth_engine_io GTest::gtest GTest::gtest_main GTest::gmock)
    if(area STREQUAL "render" OR area STREQUAL "server" OR area STREQUAL "sim")
      target_link_libraries(test_${area} PRIVATE gaitsynth_${area})
    endif()
    target_compile_definitions(test_${area} PRIVATE
      GAITSYNTH_BINARY="$<TARGET_FILE:gaitsynth>"
      GAITSYNTH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(test_${area} gaitsynth)
    gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endforeach()

# Extra test drivers (shell, browser) register themselves here.
file(GLOB EXTRA_TEST_SCRIPTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/scripts/*.sh)
foreach(script ${EXTRA_TEST_SCRIPTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME script_${name} COMMAND bash ${script} $<TARGET_FILE:gaitsynth> ${PROJECT_SOURCE_DIR})
  # a script that cannot run here (a missing tool) prints SKIPPED and exits 0: report it as skipped
  set_tests_properties(script_${name} PROPERTIES TIMEOUT 600 SKIP_REGULAR_EXPRESSION "SKIPPED")
endforeach()

# --- benchmarks --------------------------------------------------------------------------------------
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
if(BENCH_SOURCES)
  add_executable(gaitsynth_bench ${BENCH_SOURCES})
  target_link_libraries(gaitsynth_bench PRIVATE gaitsynth_engine_io gaitsynth_sim benchmark::benchmark benchmark::benchmark_main)
  foreach(layer render server)
    if(TARGET gaitsynth_${layer})
      target_link_libraries(gaitsynth_bench PRIVATE gaitsynth_${layer})
      string(TOUPPER ${layer} LAYER)
      target_compile_definitions(gaitsynth_bench PRIVATE GAITSYNTH_HAS_${LAYER}=1)
    endif()
  endforeach()
endif()
