# sigparam_proto: C++ messages and gRPC stubs generated from proto/sigparam/v1/sigparam.proto and the
# standard grpc/health/v1/health.proto; sigparam_proto_python: the Python modules (for tests and tools).

set(SIGPARAM_PROTO_FILES sigparam/v1/sigparam.proto grpc/health/v1/health.proto)
set(SIGPARAM_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(SIGPARAM_PROTO_PY_OUT ${CMAKE_CURRENT_BINARY_DIR}/python)
file(MAKE_DIRECTORY ${SIGPARAM_PROTO_OUT} ${SIGPARAM_PROTO_PY_OUT})
set(SIGPARAM_PROTO_PYTHON_DIR ${SIGPARAM_PROTO_PY_OUT} CACHE INTERNAL "generated Python stubs")

set(gen_srcs)
set(gen_py)
foreach(proto ${SIGPARAM_PROTO_FILES})
  string(REGEX REPLACE "\\.proto$" "" stem ${proto})
  set(outs ${SIGPARAM_PROTO_OUT}/${stem}.pb.cc ${SIGPARAM_PROTO_OUT}/${stem}.pb.h
           ${SIGPARAM_PROTO_OUT}/${stem}.grpc.pb.cc ${SIGPARAM_PROTO_OUT}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${SIGPARAM_PROTO_OUT}
      --grpc_out=${SIGPARAM_PROTO_OUT}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    COMMENT "protoc (C++) ${proto}")
  list(APPEND gen_srcs ${SIGPARAM_PROTO_OUT}/${stem}.pb.cc ${SIGPARAM_PROTO_OUT}/${stem}.grpc.pb.cc)
  set(pyouts ${SIGPARAM_PROTO_PY_OUT}/${stem}_pb2.py ${SIGPARAM_PROTO_PY_OUT}/${stem}_pb2_grpc.py)
  add_custom_command(
    OUTPUT ${pyouts}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --python_out=${SIGPARAM_PROTO_PY_OUT}
      --grpc_out=${SIGPARAM_PROTO_PY_OUT}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_python_plugin>
      ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    COMMENT "protoc (Python) ${proto}")
  list(APPEND gen_py ${pyouts})
endforeach()

add_library(sigparam_proto STATIC ${gen_srcs})
target_include_directories(sigparam_proto PUBLIC $<BUILD_INTERFACE:${SIGPARAM_PROTO_OUT}>)
target_link_libraries(sigparam_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

add_custom_target(sigparam_proto_python ALL DEPENDS ${gen_py})

# sigparam_proto_convert, the wire library the server and the client SDK share so the two sides
# cannot drift (headers sigparam/wire/*.h): BakeOptions and Progress <-> their sigparam.v1 messages,
# the names of sigparam.v1.JobState, and SHA-256, the blobs' content address. It uses only the
# header-only core types (bake_types.h, progress.h, status.h).
add_library(sigparam_proto_convert STATIC
  convert/bake_options.cpp convert/job_state.cpp convert/progress.cpp convert/sha256.cpp)
target_include_directories(sigparam_proto_convert PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/convert/include>
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/core/include>)
target_link_libraries(sigparam_proto_convert PUBLIC sigparam_proto sigparam_status PRIVATE OpenSSL::Crypto)
target_compile_options(sigparam_proto_convert PRIVATE -Wall -Wextra -Wno-unused-parameter)
