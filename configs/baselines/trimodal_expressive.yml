# Trimodal (Yoon et al. 2020: PoseGenerator + ConvDiscriminator) on TED-Expressive: the published values of config_expressive/multimodal_context.yml
# (HA2G @5e1fd33, trained with scripts/train.py). Keys not listed keep the defaults of the model config
# (`ha2g train --config-help`); mean_dir_vec / mean_pose empty = the skeleton tables' published statistics.
name: ted_expressive_multimodal_context
dataset: ted_expressive
model: multimodal_context
wordembed_dim: 300
random_seed: -1

# model params (the discriminator GRU 64 x 4 is a literal in the published class)
n_layers: 4
hidden_size: 300
dropout_prob: 0.3
z_type: speaker
input_context: both
conv_dis_hidden: 64
conv_dis_layers: 4

# train params
epochs: 100
batch_size: 128
learning_rate: 0.0005
discriminator_lr_weight: 0.2
loss_regression_weight: 500
loss_gan_weight: 5.0
loss_warmup: 10
loss_kld_weight: 0.1
loss_reg_weight: 0.05

# dataset params
motion_resampling_framerate: 15
n_poses: 34
n_pre_poses: 4
subdivision_stride: 10
pose_dim: 126
