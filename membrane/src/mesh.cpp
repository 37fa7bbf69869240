// Mesh connectivity lives in topology.cpp.
