# Payload accumulation (deskew, cut, frames).
sylva_test(test_mapping SOURCES mapping/test_payload_accumulator.cpp
    mapping/test_scan_registration.cpp LIBS sylva_core LABELS unit)
