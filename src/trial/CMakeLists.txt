# trial: added by the Bullet-world issue
