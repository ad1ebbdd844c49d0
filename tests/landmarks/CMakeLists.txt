skinbank_add_test(face_detector_test SOURCES face_detector_test.cpp LIBS skinbank_landmarks)
skinbank_add_test(image_landmarks_test SOURCES image_landmarks_test.cpp LIBS skinbank_landmarks skinbank_stream)
skinbank_add_test(lips_groove_test SOURCES lips_groove_test.cpp LIBS skinbank_landmarks)
find_package(dlib REQUIRED)
skinbank_add_test(frontal_face_model_test SOURCES frontal_face_model_test.cpp LIBS skinbank_landmarks dlib::dlib)
# It decodes dlib's compressed model itself, in dlib's code: built optimized and uninstrumented in the
# sanitizer build, as compute/landmarks/face_detector.cpp is.
if(SKINBANK_SANITIZE)
  set_source_files_properties(frontal_face_model_test.cpp PROPERTIES COMPILE_OPTIONS "-O2;-fno-sanitize=all")
endif()
# It reads the installed model with dlib too, for comparison: built as frontal_face_model_test.cpp is.
skinbank_add_test(shape_model_test SOURCES shape_model_test.cpp LIBS skinbank_landmarks dlib::dlib)
if(SKINBANK_SANITIZE)
  set_source_files_properties(shape_model_test.cpp PROPERTIES COMPILE_OPTIONS "-O2;-fno-sanitize=all")
endif()
