# Joint Embedding (EmbeddingNet, mode random) on TED-Expressive: the published values of config_expressive/joint_embed.yml
# (HA2G @5e1fd33, trained with scripts/train.py). Keys not listed keep the defaults of the model config
# (`ha2g train --config-help`); mean_dir_vec / mean_pose empty = the skeleton tables' published statistics.
name: ted_expressive_joint_embedding
dataset: ted_expressive
model: joint_embedding
wordembed_dim: 300
random_seed: -1

# model params (parse_args defaults; the GRU sizes are literals in the published classes)
hidden_size: 200
n_layers: 2
context_gru_hidden: 256
context_gru_layers: 2
decoder_gru_hidden: 300
decoder_gru_layers: 4

# train params
epochs: 100
batch_size: 128
learning_rate: 0.0005

# dataset params
motion_resampling_framerate: 15
n_poses: 34
n_pre_poses: 4
subdivision_stride: 10
pose_dim: 126
