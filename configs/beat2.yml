# HA2G on BEAT2 (SMPL-X motion of BEAT2's English takes as TED-Expressive keypoints; docs/training.md
# "Train HA2G on BEAT2"): the published TED-Expressive hyper-parameters (configs/ted_expressive.yml), the
# same 43-keypoint skeleton and hierarchy. Build the dataset with --normalize-with dataset so the model
# works around BEAT2's own mean pose (the trainer takes the dataset's means when mean_dir_vec is empty).
name: beat2_hierarchy
dataset: ted_expressive
model: hierarchy

wordembed_dim: 300
wordembed_path: data/fasttext/crawl-300d-2M-subword.vec
freeze_wordembed: false
random_seed: -1

n_layers: 4
hidden_size: 300
dropout_prob: 0.3
z_type: speaker
input_context: both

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

motion_resampling_framerate: 15
n_poses: 34
n_pre_poses: 4
subdivision_stride: 10
loader_workers: 4
pose_dim: 126
