# The client protocol v1 (proto/client-protocol.md): request parser and object encoders.
# Its header exposes nlohmann::ordered_json, so nlohmann_json becomes a PUBLIC dependency.
target_sources(gaitd_proto PRIVATE src/client_protocol.cpp src/json_writer.cpp)
target_link_libraries(gaitd_proto PUBLIC nlohmann_json::nlohmann_json)
