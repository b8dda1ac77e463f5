# Ablation of HA2G on TED-Expressive (paper Table 4 / supplement §7): w/o L_phy — no physical joint-angle loss.
# Every key not listed keeps the published TED-Expressive value (src/model/config.h defaults); data paths
# are given on the command line (ha2g train --data DIR) or added here. Train with
#   ha2g train --config configs/ablation_no_phy.yml ...   and evaluate the result with
#   ha2g evaluate --model RUN/best.ha2g --config configs/ablation_no_phy.yml --data DIR --ae FGD_NET
name: ted_expressive_ablation_no_phy
dataset: ted_expressive
loss_physical_weight: 0.0
