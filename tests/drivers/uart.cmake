# The serial transport over pseudo-terminals (openpty): runs on any Linux host.
gaitd_add_test(test_drivers_uart
  SOURCES test_serial_port.cpp
  LIBS gaitd::drivers util
  LABELS drivers uart)
