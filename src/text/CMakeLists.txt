# Text: word timings, vocabularies, word embeddings, text-to-speech.
ha2g_add_lib(ha2g_text SOURCES vocab.cpp embeddings.cpp words.cpp words_write.cpp tts.cpp DEPS ha2g_common ha2g_audio)
# espeak-ng (text-to-speech with word events) is used by tts.cpp only.
target_include_directories(ha2g_text PRIVATE ${ESPEAK_INCLUDE_DIR})
target_link_libraries(ha2g_text PRIVATE ${ESPEAK_LIBRARY})
