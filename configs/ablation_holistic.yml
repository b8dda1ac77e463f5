# Ablation of HA2G on TED-Expressive (paper Table 4 / supplement §7): Holistic — a single generator level produces all 42 bones (no motion hierarchy, no cascade).
# Every key not listed keeps the published TED-Expressive value (src/model/config.h defaults); data paths
# are given on the command line (ha2g train --data DIR) or added here. Train with
#   ha2g train --config configs/ablation_holistic.yml ...   and evaluate the result with
#   ha2g evaluate --model RUN/best.ha2g --config configs/ablation_holistic.yml --data DIR --ae FGD_NET
name: ted_expressive_ablation_holistic
dataset: ted_expressive
holistic: true
