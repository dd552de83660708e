# Deterministic re-run, verification and offscreen rendering of trial logs.
# The GL back-ends (OSMesa, EGL) are loaded with dlopen at run time: only their headers are needed to build.
eti_module(NAME replay DEPS eti_airway eti_sim eti_schema ${CMAKE_DL_LIBS} ${OpenCV_LIBS} PkgConfig::CAIRO)
target_include_directories(eti_replay SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# The replay viewer's window (HighGUI; Debian's OpenCV 4.6 builds it with Qt 5).
find_package(OpenCV REQUIRED COMPONENTS highgui)
target_link_libraries(eti_replay PRIVATE opencv_highgui)
