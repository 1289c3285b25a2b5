# The default config of imitation_env.benchmarl's ImitationGameTask.IMITATION_GAME: keyword
# arguments of imitation_game_v0.parallel_env (the task sets obs_type and action_type itself).
# The discrimination task of docs/LEARNED.md, as its learned populations play it: 2 agents,
# T = 10 samples per trajectory, episodes of 50 games. Without max_cycles, an evaluation rollout
# is one whole episode (50 games x 4 steps).
num_agents: 2
reward: discrimination
num_samples: 10
num_games: 50
