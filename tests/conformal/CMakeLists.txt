# Tests of conformal/ (added with the stage's implementation).
