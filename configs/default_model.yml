# The shipped demo model (models/ha2g_default.safetensors): a small HA2G on the TED-Expressive skeleton,
# trained on the synthetic espeak-ng corpus by scripts/train_default_model.sh. Everything not listed is
# the published value (configs/ted_expressive.yml).
name: ha2g_default
dataset: ted_expressive
n_layers: 2
hidden_size: 64
dropout_prob: 0.1
epochs: 5
batch_size: 32
loss_warmup: 4
loader_workers: 2
checkpoint_every: 4
eval_batch_size: 32
