# candump -L log files (proto/candump-log.md).
target_sources(gaitd_proto PRIVATE src/candump_log.cpp)
