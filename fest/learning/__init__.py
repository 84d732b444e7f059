"""Learning: policies, Q-learning, the learners with EST / F-EST, HEXQ."""
