// Property tests of the arm model (filled in by the next commit).
