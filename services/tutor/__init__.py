"""The tutor: the terminal tool a person uses, and the scripted tutor of unattended runs."""
