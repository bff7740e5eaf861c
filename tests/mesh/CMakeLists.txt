# Tests of mesh/ (added with the stage's implementation).
