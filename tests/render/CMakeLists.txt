skinbank_add_test(render_test SOURCES renderer_test.cpp LIBS skinbank_render)
# Round trip through the PNG writer of skinbank_stream, re-read with libpng.
if(TARGET skinbank_stream)
  skinbank_add_test(render_png_test SOURCES png_test.cpp LIBS skinbank_render skinbank_stream PNG::PNG)
endif()
