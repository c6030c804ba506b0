"""Unit conversions the rig uses in more than one place, each named by what it converts
(``<to>_PER_<from>``: multiply a value in <from> by it to get <to>)."""

#: m/s to km/h: v_km_per_h = v_m_per_s * KM_PER_H_PER_M_PER_S.
KM_PER_H_PER_M_PER_S = 3.6
#: km/h to m/s: v_m_per_s = v_km_per_h * M_PER_S_PER_KM_PER_H.
M_PER_S_PER_KM_PER_H = 1.0 / KM_PER_H_PER_M_PER_S
