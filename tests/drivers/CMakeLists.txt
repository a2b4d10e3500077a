# tests for drivers/
