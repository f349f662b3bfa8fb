# sylva_pipeline: wires core stages to rt threads and HAL back-ends; the configuration loader.
file(GLOB_RECURSE SYLVA_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sylva_pipeline STATIC ${SYLVA_PIPELINE_SOURCES})
target_link_libraries(sylva_pipeline PUBLIC sylva_core sylva_rt sylva_drivers sylva_http sylva_embree
                      PRIVATE tomlplusplus::tomlplusplus)
sylva_warnings(sylva_pipeline)
