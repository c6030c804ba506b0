"""The topic contract is one table in the docs and one module in the code: they agree."""
from pathlib import Path

from ev_common.topics import TOPICS, markdown_table, transport_table


def test_docs_table_is_the_module_table():
    doc = (Path(__file__).resolve().parents[2] / 'docs' / 'topics.md').read_text()
    assert markdown_table() in doc, 'regenerate with: python -m ev_common.topics'
    assert transport_table() in doc, 'regenerate with: python -m ev_common.topics'


def test_topic_names_are_unique_and_typed():
    names = [t.name for t in TOPICS]
    assert len(names) == len(set(names))
    assert all(t.type.count('/msg/') == 1 for t in TOPICS)


def test_measurement_channels_follow_the_law_contract():
    """/inverter/<side>/measurement carries the law's meas vector in its MS_* order."""
    from ev_common.switching import MS_MOTOR, MS_T, MS_VDC, MS_VDC_MEAN, N_MEAS
    from ev_common.topics import MEASUREMENT_CHANNELS as M
    assert len(M) == N_MEAS
    assert (M[MS_T], M[MS_VDC], M[MS_VDC_MEAN]) == ('t_s', 'v_dc_v', 'v_dc_mean_v')
    assert M[MS_MOTOR:MS_MOTOR + 4] == ('i_a_a_front', 'i_b_a_front', 'i_c_a_front',
                                        'omega_m_rad_per_s_front')
    assert M[MS_MOTOR + 4:MS_MOTOR + 8] == ('i_a_a_rear', 'i_b_a_rear', 'i_c_a_rear',
                                            'omega_m_rad_per_s_rear')
