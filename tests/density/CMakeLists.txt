# Tests of density/ (added with the stage's implementation).
