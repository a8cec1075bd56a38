# Pure physics and numerics: no files, no HTTP, no SQL, no JSON.
add_library(segscale_engine
  core/status.cpp
  core/team.cpp
  dem/contact/linear_oscillator.cpp
  dem/system.cpp
  dem/substeps.cpp
  analysis/profiles.cpp
  analysis/checkpoints.cpp
  analysis/scaling_fit.cpp
  analysis/validity.cpp
  analysis/mixture.cpp
  analysis/study.cpp
  analysis/background_fit.cpp
  analysis/compare.cpp
  continuum/segregation_model.cpp
  dem/shear_cell.cpp
  scene/dem_scene.cpp
  scene/range_check.cpp
  scene/continuum_scene.cpp
  scene/presets.cpp
  scene/stability.cpp
)
target_include_directories(segscale_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(segscale_engine PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixband_shared
          SUNDIALS::sunlinsolband_shared)
# The engine never reads errno after a math call nor traps on floating-point exceptions.
# -fno-math-errno: GCC otherwise guards every sqrt with a branch to the library (to set errno)
# and will not vectorise it. -fno-trapping-math: it may then compute a division or square root
# whose result a select discards (the branch-free contact law), which if-conversion needs.
# Neither changes a value: IEEE rounding, signed zeros, NaN and infinities all stay as they are.
# -ffp-contract=off: no fused multiply-adds (GCC's default fuses them wherever the target has
# them: the AVX-512 clones of the vector loops, a SEGSCALE_NATIVE build); they round once where
# a multiply and an add round twice, and a run must give the same bits on every x86-64 CPU.
target_compile_options(segscale_engine PRIVATE -fno-math-errno -fno-trapping-math -ffp-contract=off)
