// `ha2g import`: published HA2G / FGD-autoencoder checkpoints (.bin, PyTorch zip) → our files, no Python.
#include <cstdio>

#include "cli/command.h"
#include "common/error.h"
#include "convert/import.h"

namespace ha2g::cli {
namespace {

Command cmd(
    "import",
    {"FILE.bin --out MODEL.safetensors [--kind auto|ha2g|baseline|ae] [--info]",
     "published PyTorch checkpoint → our model file (restricted unpickler, nothing executed)",
     "ha2g import ted_expressive_hierarchy_checkpoint_best.bin --out ted_expressive.safetensors"},
    "Import a published checkpoint (ted_expressive_hierarchy_checkpoint_best.bin, ted_gesture_hierarchy_checkpoint_best.bin,\n"
    "a baseline's (seq2seq, speech2gesture, joint_embedding, multimodal_context: gen_dict + dis_dict, args.model) or the\n"
    "FGD network checkpoint: TED-Expressive's checkpoint_best.bin, TED Gesture's gesture_autoencoder_checkpoint_best.bin)\n"
    "into our model / FGD-net file, without Python. The pickle inside is read by a\n"
    "restricted interpreter that never executes code. Defaults reproduce the published loader, including every level\n"
    "using the last level's word embedding (--own-embeddings keeps each level's). --info only lists the contents.",
    [](CLI::App& app) {
      struct Args {
        std::string in, out, kind = "auto";
        bool info = false, tensors = false, own_emb = false, no_dis = false, f16 = false, quiet = false;
      };
      auto a = std::make_shared<Args>();
      app.add_option("checkpoint", a->in, "published .bin checkpoint (PyTorch zip)")->required();
      app.add_option("--out,-o", a->out, "output file (.safetensors): our model file, or FGD-net file for --kind ae");
      app.add_option("--kind", a->kind, "auto | ha2g (generator checkpoint) | baseline (a baseline's checkpoint) | ae (FGD network: MotionAE or TED Gesture's EmbeddingNet)")
          ->check(CLI::IsMember({"auto", "ha2g", "baseline", "ae"}));
      app.add_flag("--info", a->info, "print what is inside (args, vocabularies, state dicts) and write nothing");
      app.add_flag("--tensors", a->tensors, "with --info: list every tensor (aliases marked)");
      app.add_flag("--own-embeddings", a->own_emb,
                   "keep each generator level's own word embedding (the published loader gives all levels level 6's)");
      app.add_flag("--no-discriminator", a->no_dis, "leave out the discriminator (inference does not need it)");
      app.add_flag("--float16", a->f16, "store floating tensors as float16 (half the size)");
      app.add_flag("--quiet,-q", a->quiet, "no summary line");
      return [a]() {
        if (a->info) {
          convert::PublishedCheckpoint ck = convert::read_published_checkpoint(a->in, /*load_data=*/false);
          std::fputs(convert::describe_published(ck, a->tensors).c_str(), stdout);
          std::string kind = convert::detect_kind(ck);
          std::printf("  kind: %s\n", kind == "ae"         ? "ae (FGD autoencoder)"
                                       : kind == "baseline" ? "baseline (gen_dict + dis_dict)"
                                                            : "ha2g (generator checkpoint)");
          if (kind != "ae") {
            std::vector<std::string> unmapped;
            ModelConfig cfg = convert::config_from_published(ck, {}, &unmapped);
            std::printf("  config: model %s, dataset %s, hidden_size %lld, n_layers %lld, n_words %lld, n_speakers %lld\n",
                        enum_name(cfg.model), cfg.dataset.c_str(),
                        (long long)cfg.hidden_size, (long long)cfg.n_layers, (long long)cfg.n_words, (long long)cfg.n_speakers);
            if (!unmapped.empty()) {
              std::printf("  args not used by our config:");
              for (const auto& k : unmapped) std::printf(" %s", k.c_str());
              std::printf("\n");
            }
          }
          return 0;
        }
        if (a->out.empty()) fail("--out", "required (or use --info)");
        convert::ImportOptions o;
        o.kind = a->kind;
        o.shared_word_embedding = !a->own_emb;
        o.include_discriminator = !a->no_dis;
        o.float16 = a->f16;
        convert::ImportSummary s = convert::import_checkpoint(a->in, a->out, o);
        if (!a->quiet)
          std::printf("imported %s checkpoint %s -> %s: %lld tensors, %lld values (%lld weight-norm aliases dropped)%s\n",
                      s.kind.c_str(), a->in.c_str(), a->out.c_str(), (long long)s.tensors, (long long)s.values,
                      (long long)s.aliases_dropped,
                      s.kind == "ha2g" ? (o.shared_word_embedding ? "; all levels use level 6's word embedding (published loader)"
                                                                   : "; each level keeps its own word embedding")
                                       : "");
        return 0;
      };
    });

}  // namespace
}  // namespace ha2g::cli
