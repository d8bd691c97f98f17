"""The lab: fences.py where the exercises sit, copy.py the student's copy and check, grade.py
the teacher's grade; exercises.py at the top is its command line."""
