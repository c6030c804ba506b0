# Phases of the shipped drive cycles: name and end time (s); each phase starts where the
# previous one ends (the first at 0). Energy and distance are reported per phase.
# WLTC: UN GTR No. 15, Annex 1 (class 3: Low3, Medium3, High3, Extra High3; class 2 the same
# boundaries; class 1: Low1, Medium1, Low1), EU 2017/1151 Sub-Annex 1. The boundary samples are
# at standstill (SOURCE.md: the per-phase distances match the published ones).
# NEDC: four ECE-15 urban cycles (4 x 195 s) and the EUDC. UDDS: FTP-75's cold-start transient
# phase (0-505 s) and the stabilised phase. HWFET: one phase.
wltc_class3b: [[Low, 589], [Medium, 1022], [High, 1477], [Extra High, 1800]]
# three WLTC class 3b cycles end to end (SOURCE.md), each with its four phases
wltc_class3b_x3: [[Low 1, 589], [Medium 1, 1022], [High 1, 1477], [Extra High 1, 1800],
                  [Low 2, 2389], [Medium 2, 2822], [High 2, 3277], [Extra High 2, 3600],
                  [Low 3, 4189], [Medium 3, 4622], [High 3, 5077], [Extra High 3, 5400]]
wltc_class3a: [[Low, 589], [Medium, 1022], [High, 1477], [Extra High, 1800]]
wltc_class2: [[Low, 589], [Medium, 1022], [High, 1477], [Extra High, 1800]]
wltc_class1: [[Low, 589], [Medium, 1022], [Low 2, 1611]]
nedc: [[ECE, 780], [EUDC, 1179]]
udds: [[Transient, 505], [Stabilised, 1369]]
hwfet: [[Highway, 765]]
