# Attention Seq2Seq (text only) on TED Gesture: the published values of config/seq2seq.yml
# (HA2G @5e1fd33, trained with scripts/train.py). Keys not listed keep the defaults of the model config
# (`ha2g train --config-help`); mean_dir_vec / mean_pose empty = the skeleton tables' published statistics.
name: seq2seq
dataset: ted_gesture
model: seq2seq
wordembed_dim: 300
random_seed: -1

# model params
hidden_size: 200
n_layers: 2
dropout_prob: 0.1
z_type: none

# train params
epochs: 100
batch_size: 128
learning_rate: 0.0001
loss_regression_weight: 250
loss_kld_weight: 0.1  # weight of the continuous-motion term (published reuse of the key)
loss_reg_weight: 25   # weight of the motion-variance term
clip_grad_norm: 5

# dataset params
motion_resampling_framerate: 15
n_poses: 34
n_pre_poses: 4
subdivision_stride: 10
pose_dim: 27
