import random

from glassbot.backoff import Backoff


def test_doubles_up_to_the_cap_and_resets() -> None:
    b = Backoff(0.5, 4.0, jitter=0.0)
    assert [b.next_delay() for _ in range(6)] == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    b.reset()
    assert b.next_delay() == 0.5


def test_jitter_stays_within_its_spread() -> None:
    b = Backoff(1.0, 1.0, jitter=0.2, rng=random.Random(1))
    delays = [b.next_delay() for _ in range(100)]
    assert all(0.8 <= d <= 1.2 for d in delays)
    assert len(set(delays)) > 50
