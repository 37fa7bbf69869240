plexus_test(test_units SOURCES test_units.cpp LIBS plexus::common)
