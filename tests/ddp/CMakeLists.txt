# DDP solver tests (owner: DDP engineer). One executable for the generic solver and the Panda problems.
retro_add_test(test_ddp SOURCES test_ddp_lq.cpp LABELS ddp)
