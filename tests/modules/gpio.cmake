# GPIO: LED patterns, the debounced button and PPS on the fake back-end; libgpiod on a real chip
# when one exists (skipped otherwise).
if(NOT SYLVA_PORTABLE_ONLY)
  sylva_test(test_gpio SOURCES gpio/test_gpio.cpp LIBS sylva_drivers LABELS unit)
endif()
