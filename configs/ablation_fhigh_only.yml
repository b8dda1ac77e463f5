# Ablation of HA2G on TED-Expressive (paper Table 4 / supplement §7): f_a^high only — every level gets the high-level audio feature (no style-blended hierarchy of audio features).
# Every key not listed keeps the published TED-Expressive value (src/model/config.h defaults); data paths
# are given on the command line (ha2g train --data DIR) or added here. Train with
#   ha2g train --config configs/ablation_fhigh_only.yml ...   and evaluate the result with
#   ha2g evaluate --model RUN/best.ha2g --config configs/ablation_fhigh_only.yml --data DIR --ae FGD_NET
name: ted_expressive_ablation_fhigh_only
dataset: ted_expressive
audio_levels: high
