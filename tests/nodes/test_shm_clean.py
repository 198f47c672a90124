"""proc_util.clean_fastdds_shm: the files of a participant whose lock nobody holds go (the
segment, the port and its mutex with their lock files); a held lock keeps its files."""

from __future__ import annotations

import fcntl

from proc_util import clean_fastdds_shm


def test_only_the_files_of_dead_owners_are_removed(tmp_path):
    dead = ['fastrtps_0123456789abcdef', 'fastrtps_0123456789abcdef_el',
            'fastrtps_port7411', 'fastrtps_port7411_el', 'sem.fastrtps_port7411_mutex']
    live = ['fastrtps_fedcba9876543210', 'fastrtps_fedcba9876543210_el']
    other = ['fastrtps_port7413', 'unrelated_file']     # no lock file: not Fast DDS's to judge
    for name in dead + live + other:
        (tmp_path / name).write_bytes(b'')
    with open(tmp_path / live[1], 'ab') as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)   # a live owner's lock
        removed = clean_fastdds_shm(tmp_path)
    assert sorted(removed) == sorted(dead)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(live + other)


def test_a_missing_folder_removes_nothing(tmp_path):
    assert clean_fastdds_shm(tmp_path / 'none') == []
