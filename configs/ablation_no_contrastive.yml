# Ablation of HA2G on TED-Expressive (paper Table 4 / supplement §7): w/o contrastive — no audio–text contrastive loss (neither the f_high term nor the subtracted f_low term).
# Every key not listed keeps the published TED-Expressive value (src/model/config.h defaults); data paths
# are given on the command line (ha2g train --data DIR) or added here. Train with
#   ha2g train --config configs/ablation_no_contrastive.yml ...   and evaluate the result with
#   ha2g evaluate --model RUN/best.ha2g --config configs/ablation_no_contrastive.yml --data DIR --ae FGD_NET
name: ted_expressive_ablation_no_contrastive
dataset: ted_expressive
loss_contrastive_pos_weight: 0.0
loss_contrastive_neg_weight: 0.0
