# HA2G on TED Gesture (10 joints, 9 bones, 3-level hierarchy): the published values of config/hierarchy.yml
# (HA2G @5e1fd33). Keys not listed keep the defaults of src/model/config.h; mean_dir_vec / mean_pose empty =
# the published statistics shipped with the skeleton tables. The face-column quirk does not apply (no face bones).
name: hierarchy
dataset: ted_gesture
model: hierarchy

wordembed_dim: 300
wordembed_path: data/fasttext/crawl-300d-2M-subword.bin
random_seed: -1

# model params
n_layers: 4
hidden_size: 300
dropout_prob: 0.3
z_type: speaker
input_context: both

# train params
epochs: 100
batch_size: 256
learning_rate: 5e-4
discriminator_lr_weight: 0.2
loss_regression_weight: 70.0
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
loader_workers: 8
pose_dim: 27
