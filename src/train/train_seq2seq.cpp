// Attention Seq2Seq baseline: one published training iteration.
#include "train/train_seq2seq.h"

#include "common/error.h"

namespace ha2g::train {

Seq2SeqLoss seq2seq_loss(const torch::Tensor& out, const torch::Tensor& target, const Seq2SeqLossWeights& w) {
  require(out.sizes() == target.sizes() && out.dim() == 3 && out.size(1) >= 2, "seq2seq loss", "shapes differ");
  const double n = double(out.numel());
  Seq2SeqLoss l;
  l.mse = torch::mse_loss(out, target) * w.regression;
  l.cont = (out.slice(1, 1) - out.slice(1, 0, out.size(1) - 1)).abs().sum() / n * w.continuity;
  l.var = -torch::norm(out, 2, {1}).sum() / n * w.variance;
  l.total = l.mse + l.cont + l.var;
  return l;
}

std::pair<torch::Tensor, torch::Tensor> clip_grad_norm(const std::vector<torch::Tensor>& params, double max_norm) {
  std::vector<torch::Tensor> norms;
  for (const auto& p : params)
    if (p.grad().defined()) norms.push_back(torch::norm(p.grad().detach(), 2));
  if (norms.empty()) return {torch::zeros({}), torch::ones({})};
  auto total = torch::norm(torch::stack(norms), 2);
  auto coef = torch::clamp(max_norm / (total + 1e-6), c10::nullopt, 1.0);
  for (const auto& p : params)
    if (p.grad().defined()) p.grad().detach().mul_(coef);
  return {total, coef};
}

Seq2SeqStepResult train_step_seq2seq(Seq2SeqNet& net, torch::optim::Adam& opt, const torch::Tensor& text,
                                     const torch::Tensor& lengths, const torch::Tensor& target,
                                     const Seq2SeqLossWeights& w, double max_norm, bool capture_raw_grads) {
  Seq2SeqStepResult r;
  opt.zero_grad();
  auto out = net->forward(text, lengths, target).poses;
  auto loss = seq2seq_loss(out, target, w);
  loss.total.backward();
  if (capture_raw_grads)
    for (const auto& p : net->named_parameters())
      if (p.value().grad().defined()) r.raw_grads[p.key()] = p.value().grad().clone();
  if (max_norm > 0) std::tie(r.total_norm, r.clip_coef) = clip_grad_norm(net->parameters(), max_norm);
  opt.step();
  r.out = out.detach();
  r.loss = {loss.mse.detach(), loss.cont.detach(), loss.var.detach(), loss.total.detach()};
  r.ret["loss"] = loss.total.item<double>();
  return r;
}

}  // namespace ha2g::train
