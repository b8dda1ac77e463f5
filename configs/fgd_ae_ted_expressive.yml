# FGD feature network of TED-Expressive: the published MotionAE and its training
# (train_feature_extractor_expressive.py, config_expressive/gesture_autoencoder.yml). `ha2g train-ae --config-help`
# lists every key.
dataset: ted_expressive
latent_dim: 128
linear_leaky_slope: 1.0   # published nn.LeakyReLU(True) = identity (quirk fgd_leaky_slope1); 0.2 = fixed
epochs: 180
batch_size: 64
learning_rate: 0.0005
adam_beta1: 0.5
adam_beta2: 0.999
lr_step_epochs: 30
lr_gamma: 0.1
cos_weight: 0.001
