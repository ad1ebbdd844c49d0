# Facial landmarks from pictures of a scan: our renderer makes the pictures, dlib finds the face and
# its 68 points. dlib stays private to this target (only face_detector.cpp includes it).
find_package(dlib REQUIRED)
add_library(skinbank_landmarks STATIC
  face_detector.cpp
  image_landmarks.cpp)
target_link_libraries(skinbank_landmarks PUBLIC skinbank_core skinbank_compute skinbank_render TBB::tbb
                                         PRIVATE dlib::dlib)
