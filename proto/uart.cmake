# UART wire formats, added to gaitd_proto (included by proto/CMakeLists.txt):
#   native-uart-v1.md   gaitd's own serial frame, codec native_uart.*
#   xbus.md             Xsens Xbus / MTData2 (MTi over a UART), codec xbus.*
# byte_order.hpp (header-only) holds the explicit endian helpers the codecs use.
target_sources(gaitd_proto PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/src/native_uart.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/xbus.cpp)
