# sai_shared: math, kinematics, robot models, config loading, RT primitives, filters.
# May depend on Eigen and yaml-cpp (and liburdfdom for URDF chains) only (DESIGN.md §2).
file(GLOB_RECURSE SAI_SHARED_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SAI_SHARED_SOURCES EXCLUDE REGEX "/shared/mcap/")
add_library(sai_shared STATIC ${SAI_SHARED_SOURCES})
sai_include_view(sai_shared PUBLIC shared EXCLUDE shared/mcap)
target_link_libraries(sai_shared PUBLIC Eigen3::Eigen yaml-cpp Threads::Threads
                                 PRIVATE PkgConfig::URDFDOM)
# The build and source trees and the checkout's data folder are known to the search paths only
# (shared/config/search_path.hpp), which use them solely while the running binary is inside the
# build tree: installed binaries find their configs in /etc/sai and <prefix>/share/sai, their data
# through --data-dir / SAI_DATA_DIR / <prefix>/share/sai/data. (Tests and benches get
# SAI_DEFAULT_DATA_DIR from tests/ and bench/ CMakeLists.)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/config/search_path.cpp PROPERTIES
  COMPILE_DEFINITIONS "SAI_BUILD_TREE_DIR=\"${PROJECT_BINARY_DIR}\";SAI_SOURCE_TREE_DIR=\"${PROJECT_SOURCE_DIR}\";SAI_DEFAULT_DATA_DIR=\"${SAI_DEFAULT_DATA_DIR}\"")

# sai_mcap: the MCAP recording format (writer, reader; issue 19 §1), its own library so that only
# what records or reads recordings links zstd, lz4 and zlib (CRC-32).
pkg_check_modules(SAI_ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(SAI_LZ4 REQUIRED IMPORTED_TARGET liblz4)
find_package(ZLIB REQUIRED)
add_library(sai_mcap STATIC mcap/mcap_writer.cpp mcap/mcap_reader.cpp)
sai_include_view(sai_mcap PUBLIC shared/mcap)
target_link_libraries(sai_mcap PUBLIC sai_shared PRIVATE PkgConfig::SAI_ZSTD PkgConfig::SAI_LZ4 ZLIB::ZLIB)
