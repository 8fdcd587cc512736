# sai_liquid: the PBF solver, container geometry and liquid profiles (DESIGN.md §6).
find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(sai_liquid STATIC container.cpp liquid_profile.cpp pbf_solver.cpp)
sai_include_view(sai_liquid PUBLIC sim/liquid)
target_link_libraries(sai_liquid PUBLIC sai_shared OpenMP::OpenMP_CXX)
# Float arithmetic in the hot loops stays IEEE (no -ffast-math, no reassociation): results must
# not depend on the thread count. -fno-math-errno only drops errno from sqrt; -fno-trapping-math
# lets the compiler evaluate both sides of a select (the kernels' branch-free loops vectorise)
# and changes no result.
target_compile_options(sai_liquid PRIVATE -O3 -fno-math-errno -fno-trapping-math)
