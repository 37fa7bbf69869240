// Geometry helpers live in shapes.cpp / mask.cpp / inlet.cpp.
