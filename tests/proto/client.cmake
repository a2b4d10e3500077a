# The client protocol v1 (proto/client-protocol.md): request parsing and the encoders.
gaitd_add_test(test_proto_client
  SOURCES test_client_protocol.cpp test_json_writer.cpp
  LIBS gaitd::proto
  LABELS proto)
