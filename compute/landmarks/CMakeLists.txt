# Facial landmarks from pictures of a scan: our renderer makes the pictures, dlib finds the face and
# its 68 points. dlib stays private to this target (only face_detector.cpp includes it).
find_package(dlib REQUIRED)
add_library(skinbank_landmarks
  face_detector.cpp
  image_landmarks.cpp)
target_link_libraries(skinbank_landmarks PUBLIC skinbank_core skinbank_compute skinbank_render TBB::tbb
                                         PRIVATE dlib::dlib)

# dlib's face detector and shape model are templates, compiled into face_detector.cpp. In the
# sanitizer build (-O1, instrumented) they made every automatic fit several times slower, which is
# all of the test suite's image-landmark time, while the sanitizers would only be checking dlib's own
# code: this one file is built optimized and uninstrumented there (our code around it stays checked).
if(SKINBANK_SANITIZE)
  set_source_files_properties(face_detector.cpp PROPERTIES COMPILE_OPTIONS "-O2;-fno-sanitize=all")
endif()
