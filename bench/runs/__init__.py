"""Run machinery: the RunContext every step gets, the step runner, shard, merge and compare."""
