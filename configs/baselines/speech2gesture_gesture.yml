# Speech2Gesture (log-mel U-Net + LSGAN discriminator) on TED Gesture: the published values of config/speech2gesture.yml
# (HA2G @5e1fd33, trained with scripts/train.py). Keys not listed keep the defaults of the model config
# (`ha2g train --config-help`); mean_dir_vec / mean_pose empty = the skeleton tables' published statistics.
name: speech2gesture
dataset: ted_gesture
model: speech2gesture
wordembed_dim: 300
random_seed: -1

# model params (channel widths are literals 64/128/256 in the published classes)
s2g_width1: 64
s2g_width2: 128
s2g_width3: 256

# train params
epochs: 100
batch_size: 128
learning_rate: 0.001
discriminator_lr_weight: 0.2
loss_regression_weight: 100
loss_gan_weight: 10.0

# dataset params
motion_resampling_framerate: 15
n_poses: 34
n_pre_poses: 4
subdivision_stride: 10
pose_dim: 27
