# A tiny HA2G for tests and demos: TED-Expressive skeleton, small generators (hidden 48, 2 layers — the
# size of the parity fixtures), few epochs; trains in minutes on 2 CPU cores. Everything else as published.
name: tiny
dataset: ted_expressive
n_layers: 2
hidden_size: 48
dropout_prob: 0.3
epochs: 4
batch_size: 16
loss_warmup: 1
loader_workers: 2
checkpoint_every: 2
eval_batch_size: 16
