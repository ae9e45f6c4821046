"""The thesis reproduced: its design model, its loop and its reported numbers, side by side with ours
(docs/thesis.md).
"""
