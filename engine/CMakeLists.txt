# Pure physics and numerics: no files, no HTTP, no SQL, no JSON.
add_library(segscale_engine
  core/status.cpp
  dem/contact/linear_oscillator.cpp
  dem/system.cpp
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
target_link_libraries(segscale_engine PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixband_shared
          SUNDIALS::sunlinsolband_shared)
