"""proact.robot"""
