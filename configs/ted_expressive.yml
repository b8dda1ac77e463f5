# HA2G on TED-Expressive (43 joints, 42 bones, 6-level hierarchy): the published values of
# config_expressive/hierarchy.yml (HA2G @5e1fd33). Keys not listed keep the defaults of src/model/config.h
# (`ha2g config --help` lists them); mean_dir_vec / mean_pose empty = the dataset statistics shipped with
# the skeleton tables (the published numbers). Data paths: here or on the command line.
name: ted_expressive_hierarchy
dataset: ted_expressive
model: hierarchy

wordembed_dim: 300
wordembed_path: data/fasttext/crawl-300d-2M-subword.bin
freeze_wordembed: false
random_seed: -1

# model params
n_layers: 4
hidden_size: 300
dropout_prob: 0.3
z_type: speaker          # speaker, random, none
input_context: both      # both, audio, text, none

# train params
epochs: 100
batch_size: 96
learning_rate: 0.0005
discriminator_lr_weight: 0.2
loss_regression_weight: 250
loss_gan_weight: 5.0
loss_warmup: 10
loss_kld_weight: 0.1
loss_reg_weight: 0.05
loss_contrastive_pos_weight: 0.2
loss_contrastive_neg_weight: 0.005
loss_physical_weight: 0.01

# dataset params
motion_resampling_framerate: 15
n_poses: 34
n_pre_poses: 4
subdivision_stride: 10
loader_workers: 4
pose_dim: 126

# published quirks (DESIGN §12): defaults reproduce the published code
quirks:
  face_column_shift: true
  spec_slice_bins_quirk: true
  eps_in_eval: true
  shared_word_embedding: true
  speaker0_random: true
  fgd_leaky_slope1: true
  diversity_batch_pairs: true
  bc_add_mean: true
