skinbank_add_test(render_test SOURCES renderer_test.cpp LIBS skinbank_render)
# Round trip through the PNG writer of skinbank_stream, re-read with libpng.
if(TARGET skinbank_stream)
  skinbank_add_test(render_png_test SOURCES png_test.cpp LIBS skinbank_render skinbank_stream PNG::PNG)
endif()
# skinbank render on a bank made with skinbank add (runs the command; needs the shared data).
if(TARGET skinbank AND TARGET PNG::PNG)
  skinbank_add_test(render_bank_test SOURCES bank_render_test.cpp LIBS PNG::PNG skinbank_stream)
  target_compile_definitions(render_bank_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
  add_dependencies(render_bank_test skinbank)
endif()
