# The paper's baselines (Attention Seq2Seq, Speech2Gesture, Joint Embedding, Trimodal) and the TED Gesture FGD
# network: one block per file, published state-dict names; options.cpp maps the config onto them;
# feature_net.cpp puts either dataset's FGD network behind one interface.
ha2g_add_lib(ha2g_baselines SOURCES
  wav_encoder.cpp
  seq2seq.cpp
  speech2gesture.cpp
  embedding_net.cpp
  trimodal.cpp
  options.cpp
  feature_net.cpp
  baseline_model.cpp
  DEPS ha2g_model ha2g_common)
