"""proact.motion"""
