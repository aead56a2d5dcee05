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

set(proto_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/proto)
file(MAKE_DIRECTORY ${proto_gen_dir}/nirtrack)
add_custom_command(
  OUTPUT ${out_dir}/all.h ${proto_gen_dir}/nirtrack/messages.proto
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/idl_reflect.py --out ${out_dir}/all.h
          --include-prefix nirtrack/msg --proto-out ${proto_gen_dir}/nirtrack/messages.proto
          ${idl_paths}
  DEPENDS ${idl_paths} ${CMAKE_SOURCE_DIR}/tools/idl_reflect.py
  COMMENT "idl_reflect: nirtrack/msg/all.h, nirtrack/messages.proto"
  VERBATIM)

add_library(nirtrack_msgs STATIC ${gen_sources} ${gen_headers} ${out_dir}/all.h)
target_include_directories(nirtrack_msgs PUBLIC ${gen_dir} PRIVATE ${out_dir})
target_link_libraries(nirtrack_msgs PUBLIC fastcdr fastrtps)
# Generated code: no warnings of ours.
target_compile_options(nirtrack_msgs PRIVATE -w)
set_target_properties(nirtrack_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Protobuf schemas of recordings (docs/recording.md): the twin of every IDL
# type (nirtrack.pb.*, generated above) and the Foxglove well-known schemas the
# recorder uses (proto/foxglove, written here field for field as Foxglove's).
# nirtrack_proto holds their generated C++ classes; linking it puts every
# descriptor in the generated pool, from which the recorder writes the
# FileDescriptorSets stored in its files.
find_package(Protobuf REQUIRED)
set(foxglove_protos Vector3 Quaternion Pose PackedElementField RawImage PointCloud PosesInFrame
                    FrameTransform)
set(pb_out_dir ${CMAKE_CURRENT_BINARY_DIR}/pb)
file(MAKE_DIRECTORY ${pb_out_dir})
set(proto_inputs ${proto_gen_dir}/nirtrack/messages.proto)
set(pb_sources ${pb_out_dir}/nirtrack/messages.pb.cc)
set(pb_headers ${pb_out_dir}/nirtrack/messages.pb.h)
foreach(name ${foxglove_protos})
  list(APPEND proto_inputs ${CMAKE_CURRENT_SOURCE_DIR}/proto/foxglove/${name}.proto)
  list(APPEND pb_sources ${pb_out_dir}/foxglove/${name}.pb.cc)
  list(APPEND pb_headers ${pb_out_dir}/foxglove/${name}.pb.h)
endforeach()
add_custom_command(
  OUTPUT ${pb_sources} ${pb_headers}
  COMMAND protobuf::protoc --cpp_out=${pb_out_dir} -I ${CMAKE_CURRENT_SOURCE_DIR}/proto
          -I ${proto_gen_dir} ${proto_inputs}
  DEPENDS ${proto_inputs} protobuf::protoc
  COMMENT "protoc: nirtrack and Foxglove schemas"
  VERBATIM)
add_library(nirtrack_proto STATIC ${pb_sources} ${pb_headers})
target_include_directories(nirtrack_proto PUBLIC ${pb_out_dir})
target_link_libraries(nirtrack_proto PUBLIC protobuf::libprotobuf)
target_compile_options(nirtrack_proto PRIVATE -w)
set_target_properties(nirtrack_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
