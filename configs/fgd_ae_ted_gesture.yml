# FGD feature network of TED Gesture: the published EmbeddingNet in pose mode and its training
# (scripts/train_feature_extractor.py with config/gesture_autoencoder.yml: plain Adam, no LR schedule, loss with
# the pose-difference term). `ha2g train-ae --config-help` lists every key; latent_dim and cos_weight are
# MotionAE's (the EmbeddingNet's feature is the published 32-d fc_mu).
dataset: ted_gesture
net: embedding_net
linear_leaky_slope: 1.0   # published nn.LeakyReLU(True) = identity (quirk fgd_leaky_slope1)
epochs: 500
batch_size: 128
learning_rate: 0.0005
adam_beta1: 0.5
adam_beta2: 0.999
lr_gamma: 1.0             # no scheduler in train_feature_extractor.py: StepLR with factor 1 is a constant rate
pose_diff_loss: true      # train_feature_extractor.py (`if True`); false = train.py's train_iter_embed
