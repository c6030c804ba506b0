"""Cleanup of Fast DDS's shared-memory files (ev_common.shm): of the files created since a
snapshot, exactly those no process maps or holds open are removed; older files and files in
use are left alone."""
import mmap

from ev_common import shm


def test_only_new_files_no_process_uses_are_removed(tmp_path):
    old = tmp_path / 'fastrtps_old'
    old.write_bytes(b'x')
    before = shm.fastdds_files(tmp_path)
    assert before == {'fastrtps_old'}
    stale, held, mapped = (tmp_path / n for n in ('fastrtps_stale', 'sem.fastrtps_held',
                                                  'fastrtps_mapped'))
    for f in (stale, held, mapped):
        f.write_bytes(b'\0' * 4096)
    (tmp_path / 'other_program').write_bytes(b'x')      # not Fast DDS's: never touched
    with held.open('rb'), mapped.open('r+b') as m:
        view = mmap.mmap(m.fileno(), 4096)
        m.close()                       # only the mapping keeps it in use now
        try:
            assert shm.stale_since(before, tmp_path) == {'fastrtps_stale'}
            assert shm.remove_stale(before, tmp_path) == ['fastrtps_stale']
        finally:
            view.close()
    assert not stale.exists()
    assert old.exists() and held.exists() and mapped.exists()
    assert (tmp_path / 'other_program').exists()
    # once nobody uses them, the new ones go too
    assert shm.remove_stale(before, tmp_path) == ['fastrtps_mapped', 'sem.fastrtps_held']
