// The baselines in the training loop (trainer.cpp): their published optimizers, one published training
// iteration per kind on a dataset batch (train_iter_seq2seq / _speech2gesture / _embed / _gan), and their
// evaluation call on a validation batch.
#pragma once
#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "baselines/baseline_model.h"
#include "data/loader.h"
#include "train/checkpoint.h"

namespace ha2g::train {

// The published optimizer block: G Adam(learning_rate), D Adam(learning_rate · discriminator_lr_weight) where
// the kind has a discriminator; betas (adam_beta1, adam_beta2), eps 1e-8.
struct BaselineOptimizers {
  std::unique_ptr<torch::optim::Adam> gen, dis;
  std::vector<NamedOptimizer> named(BaselineModel& model);  // "gen", "dis": the names in the resume file
};
BaselineOptimizers make_baseline_optimizers(BaselineModel& model, const ModelConfig& cfg);

// The word vectors into the kind's word embedding (seq2seq encoder, joint embedding / trimodal text TCN).
void set_word_embeddings(BaselineModel& model, const torch::Tensor& emb);

struct BaselineStepResult {
  std::map<std::string, double> ret;  // the published returned dict
  double total = 0;                   // the generator loss that was back-propagated
};
// One published iteration of the model's kind (the caller puts the model in train mode). The D step and the
// GAN terms follow the kind's published schedule (Trimodal: after loss_warmup epochs; Speech2Gesture: always).
BaselineStepResult baseline_train_step(BaselineModel& model, BaselineOptimizers& opt, const data::Batch& b,
                                       int64_t epoch, torch::Device dev);

}  // namespace ha2g::train
