# Generates C++ for every topic type with fastddsgen (into the build tree,
# never committed) and compiles it into one library, nirtrack_msgs, together
# with the reflection header made by tools/idl_reflect.py.
set(NIRTRACK_IDL_FILES common image calibration tracking control bench)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(out_dir ${gen_dir}/nirtrack/msg)
file(MAKE_DIRECTORY ${out_dir})

set(idl_paths)
set(gen_sources)
set(gen_headers)
foreach(name ${NIRTRACK_IDL_FILES})
  list(APPEND idl_paths ${CMAKE_CURRENT_SOURCE_DIR}/${name}.idl)
endforeach()
foreach(name ${NIRTRACK_IDL_FILES})
  set(outputs ${out_dir}/${name}.cxx ${out_dir}/${name}PubSubTypes.cxx
              ${out_dir}/${name}.h ${out_dir}/${name}PubSubTypes.h)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${FASTDDSGEN} -cs -replace -I ${CMAKE_CURRENT_SOURCE_DIR} -d ${out_dir}
            ${CMAKE_CURRENT_SOURCE_DIR}/${name}.idl > ${out_dir}/${name}.fastddsgen.log
    DEPENDS ${idl_paths}
    COMMENT "fastddsgen ${name}.idl"
    VERBATIM)
  list(APPEND gen_sources ${out_dir}/${name}.cxx ${out_dir}/${name}PubSubTypes.cxx)
  list(APPEND gen_headers ${out_dir}/${name}.h ${out_dir}/${name}PubSubTypes.h)
endforeach()

add_custom_command(
  OUTPUT ${out_dir}/all.h
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/idl_reflect.py --out ${out_dir}/all.h
          --include-prefix nirtrack/msg ${idl_paths}
  DEPENDS ${idl_paths} ${CMAKE_SOURCE_DIR}/tools/idl_reflect.py
  COMMENT "idl_reflect: nirtrack/msg/all.h"
  VERBATIM)

add_library(nirtrack_msgs STATIC ${gen_sources} ${gen_headers} ${out_dir}/all.h)
target_include_directories(nirtrack_msgs PUBLIC ${gen_dir} PRIVATE ${out_dir})
target_link_libraries(nirtrack_msgs PUBLIC fastcdr fastrtps)
# Generated code: no warnings of ours.
target_compile_options(nirtrack_msgs PRIVATE -w)
set_target_properties(nirtrack_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)
