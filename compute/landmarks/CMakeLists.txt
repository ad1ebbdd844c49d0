# Facial landmarks from pictures of a scan: our renderer makes the pictures, dlib finds the face and
# its 68 points. dlib stays private to this target (only face_detector.cpp and shape_model.cpp include it,
# and the build tool below).
find_package(dlib REQUIRED)
add_library(skinbank_landmarks
  face_detector.cpp
  image_landmarks.cpp
  lips_groove.cpp
  shape_model.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/frontal_face_model.cpp)
target_link_libraries(skinbank_landmarks PUBLIC skinbank_core skinbank_compute skinbank_render TBB::tbb
                                         PRIVATE dlib::dlib)

# dlib's face detector and the shape model's evaluation (dlib's trees) are templates, compiled into
# face_detector.cpp. In the sanitizer build (-O1, instrumented) they made every automatic fit several
# times slower, which is all of the test suite's image-landmark time, while the sanitizers would only
# be checking dlib's own code: this one file is built optimized and uninstrumented there (the code
# around it stays checked, and so does shape_model.cpp, which parses the model's file).
if(SKINBANK_SANITIZE)
  set_source_files_properties(face_detector.cpp PROPERTIES COMPILE_OPTIONS "-O2;-fno-sanitize=all")
endif()

# dlib's frontal face detector, decoded from its compressed text once at build time instead of in
# every process that detects faces (embed_frontal_detector.cpp says why). The tool runs during the
# build and checks nothing but dlib's decoding: it takes the warnings but never the sanitizers.
add_executable(skinbank_embed_frontal_detector embed_frontal_detector.cpp)
target_compile_options(skinbank_embed_frontal_detector PRIVATE -Wall -Wextra -Wshadow)
target_link_libraries(skinbank_embed_frontal_detector PRIVATE dlib::dlib)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/frontal_face_model.cpp
  COMMAND skinbank_embed_frontal_detector ${CMAKE_CURRENT_BINARY_DIR}/frontal_face_model.cpp
  DEPENDS skinbank_embed_frontal_detector
  COMMENT "Decoding dlib's frontal face detector"
  VERBATIM)
