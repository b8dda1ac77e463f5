# Speech recognition and forced alignment (pocketsphinx, Debian's CMU Sphinx): words with times from speech.
ha2g_add_lib(ha2g_asr SOURCES options.cpp segment.cpp sphinx.cpp g2p.cpp wer.cpp transcribe.cpp
  DEPS ha2g_text ha2g_audio ha2g_common yaml-cpp Threads::Threads)
# pocketsphinx headers are used by sphinx.cpp only. Debian's sphinxbase.pc names /usr/include/sphinxbase,
# which does not exist (the headers are under the multiarch folder): keep the include folders that exist.
set(ha2g_sphinx_includes "")
foreach(dir ${POCKETSPHINX_INCLUDE_DIRS})
  if(EXISTS ${dir})
    list(APPEND ha2g_sphinx_includes ${dir})
  endif()
endforeach()
target_include_directories(ha2g_asr PRIVATE ${ha2g_sphinx_includes})
target_link_libraries(ha2g_asr PRIVATE ${POCKETSPHINX_LINK_LIBRARIES})
