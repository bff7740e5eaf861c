# Tests of ot/ (added with the stage's implementation).
