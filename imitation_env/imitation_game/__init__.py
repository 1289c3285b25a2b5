"""The imitation game environment; import it versioned, as ``imitation_env.imitation_game_v0``."""
