"""Learning from demonstrations (paper §3.1): solved training examples (:mod:`.demonstrations`), the
dictionary of letters and words with A/D/Pi (:mod:`.dictionary`), the Kalman filter of the lower
levels (:mod:`.kalman`, eqs. 3c-3d), the world model (:mod:`.world_model`), the Bhattacharyya
surprise (:mod:`.surprise`, eq. 7), the modified Q-learning baseline (:mod:`.qlearning`), model
files (:mod:`.model_io`) and the whole training pipeline (:mod:`.training`)."""
