# tests for proto/
