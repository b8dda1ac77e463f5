# Ablation of HA2G on TED-Expressive (paper Table 4 / supplement §7): M = 4 seed (reference) frames (supplement Table 7; M = 4 is the full model).
# Every key not listed keeps the published TED-Expressive value (src/model/config.h defaults); data paths
# are given on the command line (ha2g train --data DIR) or added here. Train with
#   ha2g train --config configs/ablation_m4.yml ...   and evaluate the result with
#   ha2g evaluate --model RUN/best.ha2g --config configs/ablation_m4.yml --data DIR --ae FGD_NET
name: ted_expressive_ablation_m4
dataset: ted_expressive
n_pre_poses: 4
n_ref_frames: 4
