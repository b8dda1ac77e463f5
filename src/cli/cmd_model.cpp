// `ha2g model`: inspect a model file and convert it (float16 storage, drop the discriminator).
#include <cstdio>
#include <filesystem>

#include "cli/command.h"
#include "common/error.h"
#include "modelfile/model_file.h"
#include "model/config.h"

namespace ha2g::cli {
namespace {

Command cmd("model",
    {"info FILE | convert IN --out OUT [--float16] [--no-discriminator]",
     "inspect a model file, or convert it (float16 storage, without the discriminator)",
     "ha2g model info models/ha2g_default.safetensors"},
            "Inspect or convert a model file.\n"
            "  ha2g model info FILE                      config, vocabulary sizes, quirks, training info\n"
            "  ha2g model convert IN --out OUT [--float16] [--no-discriminator]\n"
            "convert rewrites IN (strictly loaded) as OUT, e.g. a float16 copy for shipping (compute stays float32).",
            [](CLI::App& app) {
              struct Args {
                std::string action, in, out;
                bool f16 = false, no_dis = false;
              };
              auto a = std::make_shared<Args>();
              app.add_option("action", a->action, "info | convert")->required()->check(CLI::IsMember({"info", "convert"}));
              app.add_option("file", a->in, "model file (.safetensors)")->required();
              app.add_option("--out,-o", a->out, "convert: output model file");
              app.add_flag("--float16", a->f16, "convert: store floating tensors as float16");
              app.add_flag("--no-discriminator", a->no_dis, "convert: leave out the discriminator (not needed to generate)");
              return [a]() {
                if (a->action == "info") {
                  ModelConfig cfg;
                  ModelFileInfo info = read_model_file_info(a->in, &cfg);
                  std::printf("%s\n  hint: %s\n  words: %zu  speakers: %zu\n  training: %s\n", a->in.c_str(), info.hint.c_str(),
                              info.words.size(), info.speakers.size(), info.training.dump().c_str());
                  std::fputs(config_to_yaml(cfg).c_str(), stdout);
                  return 0;
                }
                if (a->out.empty()) fail("--out", "required for convert");
                LoadedModel m = load_model_file(a->in);
                SaveModelOptions o;
                o.float16 = a->f16;
                o.include_discriminator = m.has_discriminator && !a->no_dis;
                save_model_file(a->out, m.model, m.info, o);
                std::printf("model: wrote %s (%.1f MB)\n", a->out.c_str(),
                            double(std::filesystem::file_size(a->out)) / 1e6);
                return 0;
              };
            });

}  // namespace
}  // namespace ha2g::cli
